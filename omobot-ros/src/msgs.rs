//! The ROS 1 message types omobot speaks, generated at build time by roslibrust's code generator
//! from the vendored definitions in `omobot-ros/msgs` (`std_msgs`, `geometry_msgs`,
//! `sensor_msgs`, `nav_msgs`, `tf2_msgs`).

#![allow(missing_docs, clippy::all, unused_imports, non_camel_case_types, non_snake_case)]

include!(concat!(env!("OUT_DIR"), "/ros_msgs.rs"));

#[cfg(test)]
mod tests {
    use roslibrust::RosMessageType;

    /// The MD5 sums of Debian's generated Python messages (`python3-*-msgs`, `_md5sum`): the
    /// vendored definitions are the ones the rest of a ROS 1 graph uses.
    #[test]
    fn md5_sums_match_the_ros_distribution() {
        let cases = [
            (super::std_msgs::String::DESCRIPTION.md5sum, "992ce8a1687cec8c8bd883ec73ca41d1"),
            (super::sensor_msgs::Image::DESCRIPTION.md5sum, "060021388200f6f0f447d0fcd9c64743"),
            (super::sensor_msgs::CompressedImage::DESCRIPTION.md5sum, "8f7a12909da2c9d3332d540a0977563f"),
            (super::sensor_msgs::LaserScan::DESCRIPTION.md5sum, "90c7ef2dc6895d81024acba2ac42f369"),
            (super::nav_msgs::Odometry::DESCRIPTION.md5sum, "cd5e73d190d741a2f92e81eda573aca7"),
            (super::nav_msgs::OccupancyGrid::DESCRIPTION.md5sum, "3381f2d731d4076ec5c71b0759edbe4e"),
            (super::geometry_msgs::Twist::DESCRIPTION.md5sum, "9f195f881246fdfa2798d1d3eebca84a"),
            (super::tf2_msgs::TFMessage::DESCRIPTION.md5sum, "94810edda583a504dfda3829e70d7eec"),
        ];
        for (ours, ros) in cases {
            assert_eq!(ours, ros);
        }
    }
}
