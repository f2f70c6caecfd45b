//! ROS 2 messages of urbanscan's MCAP files, in CDR ([`urbanscan_io::cdr`]), with their
//! `ros2msg` schemas: `sensor_msgs/msg/LaserScan` (from [`urbanscan_io::ros2`]),
//! `tf2_msgs/msg/TFMessage`, and urbanscan's own ground truth,
//! `urbanscan_msgs/msg/ObjectArray` (documented in `docs/datasets.md`).

use sim::{ObjectTruth, Pose2};
use urbanscan_io::cdr::CdrWriter;
use urbanscan_io::ros2::{HEADER_DEFINITIONS, LaserScanMsg, Time, write_header};

/// The ROS 2 type name of a transform list (the reader of `urbanscan-io` takes the same).
pub use urbanscan_io::tf::TF_TYPE;
/// The ROS 2 type name of urbanscan's ground-truth object list.
pub const OBJECTS_TYPE: &str = "urbanscan_msgs/msg/ObjectArray";

/// The `ros2msg` schema of `tf2_msgs/msg/TFMessage`.
pub fn tf_schema() -> String {
    format!(
        "\
geometry_msgs/TransformStamped[] transforms
================================================================================
MSG: geometry_msgs/TransformStamped
std_msgs/Header header
string child_frame_id
geometry_msgs/Transform transform
================================================================================
MSG: geometry_msgs/Transform
geometry_msgs/Vector3 translation
geometry_msgs/Quaternion rotation
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
================================================================================
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
{HEADER_DEFINITIONS}"
    )
}

/// The definition of `urbanscan_msgs/msg/Object`, one ground-truth object at a scan's first
/// beam (field meanings as the columns of `objects.parquet`, `docs/outputs.md`).
pub const OBJECT_DEFINITION: &str = "\
uint32 instance_id
uint8 class_id
string class_name
float64 x
float64 y
float64 yaw
float64 length
float64 width
float64 vx
float64 vy
float64 speed
bool moving
uint32 beams
float64 visible_fraction
float64 world_x
float64 world_y
float64 world_yaw
float64 world_vx
float64 world_vy
";

/// The `ros2msg` schema of `urbanscan_msgs/msg/ObjectArray`.
pub fn objects_schema() -> String {
    format!(
        "\
std_msgs/Header header
urbanscan_msgs/Object[] objects
================================================================================
MSG: urbanscan_msgs/Object
{OBJECT_DEFINITION}{HEADER_DEFINITIONS}"
    )
}

/// One `geometry_msgs/TransformStamped`: `parent_from_child` at `stamp`, in the plane.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarTransform<'a> {
    /// Time of the transform.
    pub stamp: Time,
    /// `header.frame_id`: the parent frame.
    pub parent: &'a str,
    /// `child_frame_id`.
    pub child: &'a str,
    /// `parent_from_child` (x, y, yaw; z = 0, rotation about z).
    pub parent_from_child: Pose2,
}

/// A `tf2_msgs/msg/TFMessage` in CDR.
pub fn encode_tf(transforms: &[PlanarTransform<'_>]) -> Vec<u8> {
    let mut w = CdrWriter::with_capacity(128 * transforms.len().max(1));
    w.len(transforms.len());
    for t in transforms {
        write_header(&mut w, t.stamp, t.parent);
        w.string(t.child);
        let p = t.parent_from_child;
        let half = 0.5 * p.yaw;
        for v in [p.x, p.y, 0.0, 0.0, 0.0, half.sin(), half.cos()] {
            w.f64(v);
        }
    }
    w.into_bytes()
}

/// An `urbanscan_msgs/msg/ObjectArray` in CDR.
pub fn encode_objects(stamp: Time, frame_id: &str, objects: &[ObjectTruth]) -> Vec<u8> {
    let mut w = CdrWriter::with_capacity(64 + 160 * objects.len());
    write_header(&mut w, stamp, frame_id);
    w.len(objects.len());
    for o in objects {
        w.u32(o.instance_id);
        w.u8(o.class.id());
        w.string(o.class.name());
        for v in [
            o.pose_in_sensor.x,
            o.pose_in_sensor.y,
            o.pose_in_sensor.yaw,
            o.length,
            o.width,
            o.velocity_in_sensor[0],
            o.velocity_in_sensor[1],
            o.speed,
        ] {
            w.f64(v);
        }
        w.bool(o.moving);
        w.u32(o.beams);
        for v in [
            o.visible_fraction,
            o.pose_in_world.x,
            o.pose_in_world.y,
            o.pose_in_world.yaw,
            o.velocity_in_world[0],
            o.velocity_in_world[1],
        ] {
            w.f64(v);
        }
    }
    w.into_bytes()
}

/// The `sensor_msgs/msg/LaserScan` of a simulated scan: stamp of the first beam, the
/// simulator's beam geometry and timing, ranges with `+inf` for no return, no intensities.
pub fn laser_scan(scan: &sim::LaserScan, frame_id: &str) -> LaserScanMsg {
    LaserScanMsg {
        stamp: Time::from_secs(scan.stamp),
        frame_id: frame_id.to_owned(),
        angle_min: scan.angle_min,
        angle_max: scan.angle_max,
        angle_increment: scan.angle_increment,
        time_increment: scan.time_increment,
        scan_time: scan.scan_time,
        range_min: scan.range_min,
        range_max: scan.range_max,
        ranges: scan.ranges.clone(),
        intensities: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use urbanscan_io::cdr::CdrReader;

    #[test]
    fn tf_message_layout() {
        let bytes = encode_tf(&[PlanarTransform {
            stamp: Time { sec: 1, nanosec: 2 },
            parent: "map",
            child: "base_link",
            parent_from_child: Pose2::new(3.0, 4.0, std::f64::consts::FRAC_PI_2),
        }]);
        let mut r = CdrReader::new(&bytes).unwrap();
        assert_eq!(r.u32("n").unwrap(), 1);
        assert_eq!(r.i32("sec").unwrap(), 1);
        assert_eq!(r.u32("nsec").unwrap(), 2);
        assert_eq!(r.string("frame").unwrap(), "map");
        assert_eq!(r.string("child").unwrap(), "base_link");
        let v: Vec<f64> = (0..7).map(|_| r.f64("v").unwrap()).collect();
        assert_eq!(&v[..3], &[3.0, 4.0, 0.0]);
        assert!((v[5] - 0.5f64.sqrt()).abs() < 1e-12 && (v[6] - 0.5f64.sqrt()).abs() < 1e-12);
        assert!(r.u8("end").is_err());
        // After the header: count 0..4, stamp 4..12, "map" 12..20, "base_link" 20..34, then
        // padding to the 8-aligned translation at 40, and 7 float64.
        assert_eq!(bytes.len(), 4 + 40 + 56);
    }

    #[test]
    fn object_array_layout() {
        let o = ObjectTruth {
            instance_id: 7,
            class: sim::Class::Car,
            pose_in_sensor: Pose2::new(1.0, 2.0, 0.1),
            pose_in_world: Pose2::new(10.0, 20.0, 0.2),
            length: 4.5,
            width: 1.8,
            velocity_in_world: [3.0, 0.0],
            velocity_in_sensor: [2.9, 0.1],
            speed: 3.0,
            moving: true,
            beams: 12,
            visible_fraction: 0.5,
        };
        let bytes = encode_objects(Time { sec: 0, nanosec: 5 }, "laser", &[o]);
        let mut r = CdrReader::new(&bytes).unwrap();
        r.i32("sec").unwrap();
        r.u32("nsec").unwrap();
        assert_eq!(r.string("frame").unwrap(), "laser");
        assert_eq!(r.u32("n").unwrap(), 1);
        assert_eq!(r.u32("id").unwrap(), 7);
        assert_eq!(r.u8("class").unwrap(), 6);
        assert_eq!(r.string("name").unwrap(), "car");
        assert_eq!(r.f64("x").unwrap(), 1.0);
        for _ in 0..7 {
            r.f64("f").unwrap();
        }
        assert!(r.bool("moving").unwrap());
        assert_eq!(r.u32("beams").unwrap(), 12);
        assert_eq!(r.f64("visible").unwrap(), 0.5);
        for _ in 0..5 {
            r.f64("w").unwrap();
        }
        assert!(r.u8("end").is_err());
        assert!(objects_schema().contains("MSG: urbanscan_msgs/Object\nuint32 instance_id\n"));
    }
}
