//! ROS 2 `sensor_msgs/msg/LaserScan` in CDR ([`super::cdr`]), with its `ros2msg` schema
//! text as MCAP files carry it.

use super::cdr::{CdrError, CdrReader, CdrWriter};

/// The ROS 2 type name of a laser scan.
pub const LASER_SCAN_TYPE: &str = "sensor_msgs/msg/LaserScan";

/// Separator between a message definition and the definitions it depends on, in a
/// `ros2msg` schema.
pub const DEFINITION_SEPARATOR: &str =
    "================================================================================\n";

/// `std_msgs/Header` and `builtin_interfaces/Time`, as dependencies in a `ros2msg` schema.
pub const HEADER_DEFINITIONS: &str = "\
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
";

/// The `ros2msg` schema of `sensor_msgs/msg/LaserScan` (its definition, then those of the
/// types it uses).
pub fn laser_scan_schema() -> String {
    format!(
        "\
std_msgs/Header header
float32 angle_min
float32 angle_max
float32 angle_increment
float32 time_increment
float32 scan_time
float32 range_min
float32 range_max
float32[] ranges
float32[] intensities
{HEADER_DEFINITIONS}"
    )
}

/// A ROS 2 time (`builtin_interfaces/msg/Time`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, 0 to 999,999,999.
    pub nanosec: u32,
}

impl Time {
    /// The time nearest to `seconds` (rounded to the nanosecond; saturated outside the
    /// range of `int32` seconds; NaN gives 0).
    pub fn from_secs(seconds: f64) -> Time {
        let ns = (seconds * 1e9).round();
        let ns = if ns.is_nan() { 0 } else { ns as i64 };
        let sec = ns.div_euclid(1_000_000_000);
        let nanosec = ns.rem_euclid(1_000_000_000) as u32;
        match i32::try_from(sec) {
            Ok(sec) => Time { sec, nanosec },
            Err(_) if sec < 0 => Time {
                sec: i32::MIN,
                nanosec: 0,
            },
            Err(_) => Time {
                sec: i32::MAX,
                nanosec: 999_999_999,
            },
        }
    }

    /// Seconds.
    pub fn as_secs(self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    /// Nanoseconds since the epoch, as MCAP log times are written (0 for a negative time).
    pub fn as_nanos(self) -> u64 {
        let ns = i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec);
        u64::try_from(ns).unwrap_or(0)
    }
}

/// Writes a `std_msgs/Header`.
pub fn write_header(w: &mut CdrWriter, stamp: Time, frame_id: &str) {
    w.i32(stamp.sec);
    w.u32(stamp.nanosec);
    w.string(frame_id);
}

/// Reads a `std_msgs/Header`.
pub fn read_header(r: &mut CdrReader<'_>) -> Result<(Time, String), CdrError> {
    let sec = r.i32("header.stamp.sec")?;
    let nanosec = r.u32("header.stamp.nanosec")?;
    let frame_id = r.string("header.frame_id")?;
    Ok((Time { sec, nanosec }, frame_id))
}

/// A `sensor_msgs/msg/LaserScan`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LaserScanMsg {
    /// `header.stamp`: time of the first beam.
    pub stamp: Time,
    /// `header.frame_id`.
    pub frame_id: String,
    /// Bearing of the first beam, radians.
    pub angle_min: f32,
    /// Bearing of the last beam, radians.
    pub angle_max: f32,
    /// Bearing step, radians.
    pub angle_increment: f32,
    /// Time between beams, seconds.
    pub time_increment: f32,
    /// Time between scans, seconds.
    pub scan_time: f32,
    /// Smallest valid range, metres.
    pub range_min: f32,
    /// Largest valid range, metres.
    pub range_max: f32,
    /// Ranges, metres; `+inf` for no return (REP 117).
    pub ranges: Vec<f32>,
    /// Intensities (empty when the device reports none).
    pub intensities: Vec<f32>,
}

impl LaserScanMsg {
    /// The message in little-endian CDR.
    pub fn encode(&self) -> Vec<u8> {
        let mut w =
            CdrWriter::with_capacity(64 + self.frame_id.len() + 4 * (self.ranges.len() + 2));
        write_header(&mut w, self.stamp, &self.frame_id);
        for v in [
            self.angle_min,
            self.angle_max,
            self.angle_increment,
            self.time_increment,
            self.scan_time,
            self.range_min,
            self.range_max,
        ] {
            w.f32(v);
        }
        w.f32_seq(&self.ranges);
        w.f32_seq(&self.intensities);
        w.into_bytes()
    }

    /// Reads a message in CDR (either byte order).
    pub fn decode(data: &[u8]) -> Result<LaserScanMsg, CdrError> {
        let mut r = CdrReader::new(data)?;
        let (stamp, frame_id) = read_header(&mut r)?;
        Ok(LaserScanMsg {
            stamp,
            frame_id,
            angle_min: r.f32("angle_min")?,
            angle_max: r.f32("angle_max")?,
            angle_increment: r.f32("angle_increment")?,
            time_increment: r.f32("time_increment")?,
            scan_time: r.f32("scan_time")?,
            range_min: r.f32("range_min")?,
            range_max: r.f32("range_max")?,
            ranges: r.f32_seq("ranges")?,
            intensities: r.f32_seq("intensities")?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_from_seconds() {
        assert_eq!(
            Time::from_secs(1.5),
            Time {
                sec: 1,
                nanosec: 500_000_000
            }
        );
        assert_eq!(
            Time::from_secs(-0.25),
            Time {
                sec: -1,
                nanosec: 750_000_000
            }
        );
        let t = Time::from_secs(2.0 / 75.0);
        assert!((t.as_secs() - 2.0 / 75.0).abs() < 1e-9);
        assert_eq!(Time::from_secs(1e12).sec, i32::MAX);
        assert_eq!(Time::from_secs(f64::NAN), Time::default());
        assert_eq!(Time::from_secs(3.0).as_nanos(), 3_000_000_000);
    }

    #[test]
    fn laser_scan_layout_and_round_trip() {
        let msg = LaserScanMsg {
            stamp: Time { sec: 2, nanosec: 7 },
            frame_id: "laser".into(),
            angle_min: -1.5,
            angle_max: 1.5,
            angle_increment: 0.5,
            time_increment: 1e-4,
            scan_time: 0.02,
            range_min: 0.1,
            range_max: 80.0,
            ranges: vec![1.0, f32::INFINITY, 3.0],
            intensities: vec![],
        };
        let bytes = msg.encode();
        // header 4 + sec 4 + nanosec 4 + frame_id (4 + 6, padded to 12) + 7 floats
        // + ranges (4 + 12) + intensities (4).
        assert_eq!(bytes.len(), 4 + 8 + 12 + 28 + 16 + 4);
        assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
        assert_eq!(&bytes[12..16], &6u32.to_le_bytes());
        assert_eq!(&bytes[16..22], b"laser\0");
        assert_eq!(&bytes[24..28], &(-1.5f32).to_le_bytes());
        assert_eq!(LaserScanMsg::decode(&bytes).unwrap(), msg);
        assert!(LaserScanMsg::decode(&bytes[..bytes.len() - 1]).is_err());
        assert!(laser_scan_schema().contains("MSG: builtin_interfaces/Time\nint32 sec\n"));
    }
}
