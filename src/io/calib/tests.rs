//! Unit tests of the tree builders and the detection.

use super::*;

#[test]
fn placeholder_detection() {
    assert!(looks_yaml("camera_matrix: !!opencv-matrix"));
}
