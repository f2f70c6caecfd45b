//! ROS 2 transforms (`tf2_msgs/msg/TFMessage` on `/tf` and `/tf_static`) as a prior for
//! registration: the odometry pose of a scan's frame is the chain of the latest transforms
//! from that frame up to the root of its tree (`odom` or `map` in a typical bag).
//!
//! Planar: of each 3D transform only x, y and the rotation about z (yaw) are kept. No
//! interpolation: a scan takes the latest transforms read before it in the file (recorders
//! write messages in arrival order), and gets no odometry when the chain has no dynamic
//! (`/tf`) edge or its newest dynamic edge is older than [`MAX_AGE`].

use std::collections::BTreeMap;

use super::cdr::{CdrError, CdrReader};
use super::ros2::{Time, read_header};
use detector::scan::Pose2;

/// The ROS 2 type name of a transform list.
pub const TF_TYPE: &str = "tf2_msgs/msg/TFMessage";

/// The oldest a dynamic transform may be, relative to the scan, to give it odometry,
/// seconds.
pub const MAX_AGE: f64 = 0.5;

/// Longest chain followed (a cycle in a malformed tree stops here).
const MAX_DEPTH: usize = 64;

/// One transform of a `TFMessage`, planar.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarTransform {
    /// `header.stamp`.
    pub stamp: Time,
    /// `header.frame_id`: the parent frame.
    pub parent: String,
    /// `child_frame_id`.
    pub child: String,
    /// The child's pose in the parent frame (x, y and yaw of the 3D transform).
    pub parent_from_child: Pose2,
}

/// Reads a `tf2_msgs/msg/TFMessage` in CDR (either byte order).
pub fn decode_tf(data: &[u8]) -> Result<Vec<PlanarTransform>, CdrError> {
    let mut r = CdrReader::new(data)?;
    let count = r.u32("transforms length")?;
    let mut transforms = Vec::new();
    for _ in 0..count {
        let (stamp, parent) = read_header(&mut r)?;
        let child = r.string("child_frame_id")?;
        let x = r.f64("transform.translation.x")?;
        let y = r.f64("transform.translation.y")?;
        let _z = r.f64("transform.translation.z")?;
        let qx = r.f64("transform.rotation.x")?;
        let qy = r.f64("transform.rotation.y")?;
        let qz = r.f64("transform.rotation.z")?;
        let qw = r.f64("transform.rotation.w")?;
        // Yaw of a unit quaternion (ZYX convention), robust to a non-unit norm.
        let theta = (2.0 * (qw * qz + qx * qy)).atan2(qw * qw + qx * qx - qy * qy - qz * qz);
        transforms.push(PlanarTransform {
            stamp,
            parent,
            child,
            parent_from_child: Pose2 { x, y, theta },
        });
    }
    Ok(transforms)
}

#[derive(Clone, Debug)]
struct Edge {
    parent: String,
    parent_from_child: Pose2,
    stamp: f64,
    dynamic: bool,
}

/// The latest transform of every frame (child → parent), as read so far.
#[derive(Clone, Debug, Default)]
pub struct TfTree {
    edges: BTreeMap<String, Edge>,
}

impl TfTree {
    /// Takes the transforms of one message; `dynamic` for `/tf`, not for `/tf_static`.
    pub fn insert(&mut self, transforms: Vec<PlanarTransform>, dynamic: bool) {
        for t in transforms {
            if t.child.is_empty() || t.child == t.parent {
                continue;
            }
            self.edges.insert(
                t.child,
                Edge {
                    parent: t.parent,
                    parent_from_child: t.parent_from_child,
                    stamp: t.stamp.as_secs(),
                    dynamic,
                },
            );
        }
    }

    /// The pose of `frame` in the root of its tree at time `stamp`: `None` when `frame` has
    /// no parent, when no edge of the chain is dynamic, or when the newest dynamic edge is
    /// older than [`MAX_AGE`].
    pub fn root_from(&self, frame: &str, stamp: f64) -> Option<Pose2> {
        let mut pose = Pose2 {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        };
        let mut current = frame;
        let mut newest_dynamic: Option<f64> = None;
        for _ in 0..MAX_DEPTH {
            let Some(edge) = self.edges.get(current) else {
                break;
            };
            pose = edge.parent_from_child.compose(&pose);
            if edge.dynamic {
                newest_dynamic = Some(newest_dynamic.map_or(edge.stamp, |s| s.max(edge.stamp)));
            }
            current = &edge.parent;
        }
        let newest = newest_dynamic?;
        (current != frame && stamp - newest <= MAX_AGE).then_some(pose)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cdr::CdrWriter;
    use crate::ros2::write_header;

    fn tf_bytes(transforms: &[(f64, &str, &str, [f64; 3], f64)]) -> Vec<u8> {
        let mut w = CdrWriter::new();
        w.len(transforms.len());
        for (stamp, parent, child, xyz, yaw) in transforms {
            write_header(&mut w, Time::from_secs(*stamp), parent);
            w.string(child);
            let half = 0.5 * yaw;
            for v in [xyz[0], xyz[1], xyz[2], 0.0, 0.0, half.sin(), half.cos()] {
                w.f64(v);
            }
        }
        w.into_bytes()
    }

    #[test]
    fn chains_compose_from_the_frame_to_the_root() {
        let mut tree = TfTree::default();
        // base_link → laser: 1 m forward, turned 90°; odom → base_link: (10, 0), 90°.
        let statics = tf_bytes(&[(
            0.0,
            "base_link",
            "laser",
            [1.0, 0.0, 0.3],
            0.5 * std::f64::consts::PI,
        )]);
        tree.insert(decode_tf(&statics).unwrap(), false);
        assert_eq!(tree.root_from("laser", 0.0), None, "no dynamic edge yet");
        let odom = tf_bytes(&[(
            2.0,
            "odom",
            "base_link",
            [10.0, 0.0, 0.0],
            0.5 * std::f64::consts::PI,
        )]);
        tree.insert(decode_tf(&odom).unwrap(), true);
        // The laser sits at odom (10, 1), facing 180°.
        let p = tree.root_from("laser", 2.1).unwrap();
        assert!(
            (p.x - 10.0).abs() < 1e-12 && (p.y - 1.0).abs() < 1e-12,
            "{p:?}"
        );
        assert!(
            (p.theta.abs() - std::f64::consts::PI).abs() < 1e-12,
            "{p:?}"
        );
        assert_eq!(tree.root_from("laser", 2.0 + MAX_AGE + 0.01), None, "stale");
        assert_eq!(tree.root_from("camera", 2.0), None, "unknown frame");
        // A newer transform replaces the older one.
        let odom = tf_bytes(&[(3.0, "odom", "base_link", [11.0, 0.0, 0.0], 0.0)]);
        tree.insert(decode_tf(&odom).unwrap(), true);
        let p = tree.root_from("laser", 3.0).unwrap();
        assert!((p.x - 12.0).abs() < 1e-12 && p.y.abs() < 1e-12, "{p:?}");
    }

    #[test]
    fn cycles_and_truncated_messages_do_not_hang_or_panic() {
        let mut tree = TfTree::default();
        let cycle = tf_bytes(&[
            (1.0, "a", "b", [1.0, 0.0, 0.0], 0.0),
            (1.0, "b", "a", [1.0, 0.0, 0.0], 0.0),
        ]);
        tree.insert(decode_tf(&cycle).unwrap(), true);
        // Followed to the depth limit, then given up on: no hang, no panic.
        let _ = tree.root_from("a", 1.0);
        let bytes = tf_bytes(&[(1.0, "odom", "base_link", [1.0, 2.0, 0.0], 0.1)]);
        for cut in 0..bytes.len() {
            assert!(decode_tf(&bytes[..cut]).is_err(), "cut at {cut}");
        }
    }
}
