//! The spellings of the public option enums, written once: each enum's table gives `ALL`,
//! `name()`, `Display`, `FromStr` and serde (as the same strings), so the CLI, the service's
//! query string and JSON files all accept exactly the same words.

/// Implements `ALL`, `name`, `Display`, `FromStr` and serde for a fieldless enum from a table
/// of `Variant => "spelling"`; `$what` names the option in the `FromStr` error.
macro_rules! spelled_enum {
    ($ty:ident, $what:literal, { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every value, in the order the CLI lists them.
            pub const ALL: [$ty; [$($name),+].len()] = [$($ty::$variant),+];

            /// The value's spelling (the CLI's, the query string's and JSON's).
            pub const fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $ty {
            type Err = crate::error::Error;

            /// Parses the spelling of [`name`](Self::name) (case-sensitive, as the CLI).
            fn from_str(s: &str) -> crate::error::Result<Self> {
                match s {
                    $($name => Ok($ty::$variant),)+
                    _ => Err(crate::error::Error::param(
                        $what,
                        format!(
                            "{:?} (use {})",
                            crate::error::clip(s),
                            crate::names::one_of(&[$($name),+])
                        ),
                    )),
                }
            }
        }

        impl serde::Serialize for $ty {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> serde::Deserialize<'de> for $ty {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let s = <std::borrow::Cow<'de, str> as serde::Deserialize>::deserialize(d)?;
                s.parse().map_err(serde::de::Error::custom)
            }
        }
    };
}

pub(crate) use spelled_enum;

/// `a, b or c`.
pub(crate) fn one_of(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}
