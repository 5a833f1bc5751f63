//! Lie groups (placeholder until the real module lands).

/// Placeholder error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LieError {
    /// Placeholder.
    #[error("not a rotation")]
    NotARotation,
}

/// Placeholder rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SO3(glam::DQuat);
impl SO3 {
    /// Identity.
    pub fn identity() -> Self {
        SO3(glam::DQuat::IDENTITY)
    }
    /// Matrix.
    pub fn matrix(&self) -> glam::DMat3 {
        glam::DMat3::from_quat(self.0)
    }
}
