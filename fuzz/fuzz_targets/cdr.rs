//! CDR decoding of the two ROS 2 messages read from MCAP: `sensor_msgs/LaserScan` and
//! `tf2_msgs/TFMessage`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = urbanscan_io::ros2::LaserScanMsg::decode(data);
    let _ = urbanscan_io::tf::decode_tf(data);
});
