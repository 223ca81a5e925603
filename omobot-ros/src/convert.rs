//! Conversions between ROS 1 messages and omobot's types: `sensor_msgs/LaserScan` ↔
//! [`omobot_core::LaserScan`], `sensor_msgs/Image` / `CompressedImage` ↔ [`image::RgbImage`],
//! `nav_msgs/OccupancyGrid` ↔ [`omobot_patrol::OccupancyGrid`], and `nav_msgs/Odometry` /
//! `geometry_msgs/TransformStamped` from planar poses.

use image::RgbImage;
use omobot_core::LaserScan;
use omobot_drive::{BodyTwist, Pose2};
use omobot_patrol::{Cell, OccupancyGrid};
use roslibrust::codegen::integral_types::Time;

use crate::error::RosError;
use crate::msgs::{geometry_msgs, nav_msgs, sensor_msgs, std_msgs};

/// Largest number of rays a LaserScan may carry.
pub const MAX_SCAN_RAYS: usize = 100_000;
/// Largest image (pixels) read from a message.
pub const MAX_IMAGE_PIXELS: u64 = omobot_vision::MAX_IMAGE_PIXELS;
/// Largest occupancy grid (cells) read from a message.
pub const MAX_GRID_CELLS: usize = 100_000_000;

/// A ROS time from seconds (non-negative; negative times are clamped to zero).
pub fn stamp_of(t_s: f64) -> Time {
    let t_s = if t_s.is_finite() { t_s.max(0.0) } else { 0.0 };
    let secs = t_s.floor();
    let nsecs = ((t_s - secs) * 1e9).round().min(999_999_999.0);
    Time { secs: secs.min(f64::from(i32::MAX)) as i32, nsecs: nsecs as i32 }
}

/// Seconds of a ROS time.
pub fn seconds_of(t: &Time) -> f64 {
    f64::from(t.secs) + f64::from(t.nsecs) * 1e-9
}

/// A header in `frame_id` at `t_s`.
fn header(frame_id: &str, t_s: f64) -> std_msgs::Header {
    std_msgs::Header { seq: 0, stamp: stamp_of(t_s), frame_id: frame_id.to_string() }
}

/// A LaserScan message of `scan` in `frame_id` at `t_s` (NaN ranges stay NaN: "no return").
pub fn scan_to_ros(scan: &LaserScan, frame_id: &str, t_s: f64, scan_time_s: f64) -> sensor_msgs::LaserScan {
    let n = scan.ranges_m.len();
    let angle_max = scan.angle_min_rad + scan.angle_increment_rad * (n.saturating_sub(1)) as f64;
    sensor_msgs::LaserScan {
        header: header(frame_id, t_s),
        angle_min: scan.angle_min_rad as f32,
        angle_max: angle_max as f32,
        angle_increment: scan.angle_increment_rad as f32,
        time_increment: if n > 0 { (scan_time_s / n as f64) as f32 } else { 0.0 },
        scan_time: scan_time_s as f32,
        range_min: scan.range_min_m as f32,
        range_max: scan.range_max_m as f32,
        ranges: scan.ranges_m.iter().map(|&r| r as f32).collect(),
        intensities: Vec::new(),
    }
}

/// omobot's LaserScan of a message (at most [`MAX_SCAN_RAYS`] rays, finite angles).
pub fn scan_from_ros(msg: &sensor_msgs::LaserScan) -> Result<LaserScan, RosError> {
    if msg.ranges.len() > MAX_SCAN_RAYS {
        return Err(RosError::invalid("LaserScan", format!("{} rays (at most {MAX_SCAN_RAYS})", msg.ranges.len())));
    }
    if !msg.angle_min.is_finite() || !msg.angle_increment.is_finite() {
        return Err(RosError::invalid("LaserScan", "angle_min or angle_increment is not finite"));
    }
    Ok(LaserScan {
        angle_min_rad: f64::from(msg.angle_min),
        angle_increment_rad: f64::from(msg.angle_increment),
        ranges_m: msg.ranges.iter().map(|&r| f64::from(r)).collect(),
        range_min_m: f64::from(msg.range_min),
        range_max_m: f64::from(msg.range_max),
    })
}

/// An `rgb8` Image message of `image` (its pixels copied; see [`rgb_into_image`]).
pub fn rgb_to_image(image: &RgbImage, frame_id: &str, t_s: f64) -> sensor_msgs::Image {
    rgb_into_image(image.clone(), frame_id, t_s)
}

/// An `rgb8` Image message holding `image`'s pixels (moved, not copied).
pub fn rgb_into_image(image: RgbImage, frame_id: &str, t_s: f64) -> sensor_msgs::Image {
    let (width, height) = image.dimensions();
    sensor_msgs::Image {
        header: header(frame_id, t_s),
        height,
        width,
        encoding: "rgb8".to_string(),
        is_bigendian: 0,
        step: width * 3,
        data: image.into_raw(),
    }
}

/// The RGB picture of an Image message it consumes: a packed `rgb8` message's bytes become the
/// picture without a copy; other encodings and padded rows are converted as [`image_to_rgb`].
pub fn image_into_rgb(msg: sensor_msgs::Image) -> Result<RgbImage, RosError> {
    let packed = u64::from(msg.step) == u64::from(msg.width) * 3
        && msg.data.len() as u64 == u64::from(msg.step) * u64::from(msg.height)
        && u64::from(msg.width) * u64::from(msg.height) <= MAX_IMAGE_PIXELS;
    if msg.encoding == "rgb8" && packed && msg.width > 0 && msg.height > 0 {
        let (w, h) = (msg.width, msg.height);
        return RgbImage::from_raw(w, h, msg.data).ok_or_else(|| RosError::invalid("Image", "data does not fit the size"));
    }
    image_to_rgb(&msg)
}

/// The RGB picture of an Image message (`rgb8`, `bgr8`, `rgba8`, `bgra8` or `mono8`; at most
/// [`MAX_IMAGE_PIXELS`] pixels; `step` and `data` must agree with the size).
pub fn image_to_rgb(msg: &sensor_msgs::Image) -> Result<RgbImage, RosError> {
    let channels: u32 = match msg.encoding.as_str() {
        "rgb8" | "bgr8" => 3,
        "rgba8" | "bgra8" => 4,
        "mono8" | "8UC1" => 1,
        other => return Err(RosError::Encoding(other.to_string())),
    };
    let (w, h) = (msg.width, msg.height);
    if w == 0 || h == 0 || u64::from(w) * u64::from(h) > MAX_IMAGE_PIXELS {
        return Err(RosError::invalid("Image", format!("{w}×{h} pixels (1 to {MAX_IMAGE_PIXELS})")));
    }
    let row = u64::from(w) * u64::from(channels);
    if u64::from(msg.step) < row {
        return Err(RosError::invalid("Image", format!("step {} is shorter than a row of {row} bytes", msg.step)));
    }
    let needed = u64::from(msg.step) * u64::from(h - 1) + row;
    if (msg.data.len() as u64) < needed {
        return Err(RosError::invalid("Image", format!("{} data bytes, {needed} needed", msg.data.len())));
    }
    let mut out = RgbImage::new(w, h);
    let step = msg.step as usize;
    let bgr = msg.encoding.starts_with("bgr");
    for (y, out_row) in out.rows_mut().enumerate() {
        let src = &msg.data[y * step..];
        for (x, px) in out_row.enumerate() {
            let p = &src[x * channels as usize..];
            px.0 = match channels {
                1 => [p[0], p[0], p[0]],
                _ if bgr => [p[2], p[1], p[0]],
                _ => [p[0], p[1], p[2]],
            };
        }
    }
    Ok(out)
}

/// The RGB picture of a CompressedImage message (JPEG or PNG, through omobot-vision's bounded
/// decoder).
pub fn compressed_to_rgb(msg: &sensor_msgs::CompressedImage) -> Result<RgbImage, RosError> {
    omobot_vision::decode_rgb(&msg.data).map_err(RosError::Decode)
}

/// A quaternion (x, y, z, w) of a rotation by `yaw_rad` about z.
pub fn yaw_quaternion(yaw_rad: f64) -> geometry_msgs::Quaternion {
    let half = 0.5 * yaw_rad;
    geometry_msgs::Quaternion { x: 0.0, y: 0.0, z: half.sin(), w: half.cos() }
}

/// The yaw of a quaternion, radians in (−π, π].
pub fn quaternion_yaw(q: &geometry_msgs::Quaternion) -> f64 {
    let yaw = (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z));
    omobot_core::wrap_to_pi(yaw)
}

/// A pose message of a planar pose.
fn pose_msg(pose: &Pose2) -> geometry_msgs::Pose {
    geometry_msgs::Pose { position: geometry_msgs::Point { x: pose.x_m, y: pose.y_m, z: 0.0 }, orientation: yaw_quaternion(pose.theta_rad) }
}

/// The Odometry message `T_odom_base` (`pose` in `odom_frame`) with the body `twist` in `base_frame`.
pub fn odometry(pose: &Pose2, twist: &BodyTwist, odom_frame: &str, base_frame: &str, t_s: f64) -> nav_msgs::Odometry {
    nav_msgs::Odometry {
        header: header(odom_frame, t_s),
        child_frame_id: base_frame.to_string(),
        pose: geometry_msgs::PoseWithCovariance { pose: pose_msg(pose), ..Default::default() },
        twist: geometry_msgs::TwistWithCovariance {
            twist: geometry_msgs::Twist {
                linear: geometry_msgs::Vector3 { x: twist.vx_m_s, y: twist.vy_m_s, z: 0.0 },
                angular: geometry_msgs::Vector3 { x: 0.0, y: 0.0, z: twist.wz_rad_s },
            },
            ..Default::default()
        },
    }
}

/// The transform `T_parent_child` of a planar pose (`child` in `parent`), at height `z_m`.
pub fn transform(parent: &str, child: &str, pose: &Pose2, z_m: f64, t_s: f64) -> geometry_msgs::TransformStamped {
    geometry_msgs::TransformStamped {
        header: header(parent, t_s),
        child_frame_id: child.to_string(),
        transform: geometry_msgs::Transform {
            translation: geometry_msgs::Vector3 { x: pose.x_m, y: pose.y_m, z: z_m },
            rotation: yaw_quaternion(pose.theta_rad),
        },
    }
}

/// The body twist of a `geometry_msgs/Twist` (x forward, y left, yaw rate about z).
pub fn twist_from_ros(msg: &geometry_msgs::Twist) -> BodyTwist {
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    BodyTwist { vx_m_s: finite(msg.linear.x), vy_m_s: finite(msg.linear.y), wz_rad_s: finite(msg.angular.z) }
}

/// The OccupancyGrid message of a grid in `frame_id` (free 0, occupied 100, unknown −1; origin
/// without rotation).
pub fn grid_to_ros(grid: &OccupancyGrid, frame_id: &str, t_s: f64) -> nav_msgs::OccupancyGrid {
    nav_msgs::OccupancyGrid {
        header: header(frame_id, t_s),
        info: nav_msgs::MapMetaData {
            map_load_time: stamp_of(t_s),
            resolution: grid.resolution_m as f32,
            width: grid.width as u32,
            height: grid.height as u32,
            origin: pose_msg(&Pose2::new(grid.origin_m.0, grid.origin_m.1, 0.0)),
        },
        data: grid
            .cells
            .iter()
            .map(|c| match c {
                Cell::Free => 0,
                Cell::Occupied => 100,
                Cell::Unknown => -1,
            })
            .collect(),
    }
}

/// The grid of an OccupancyGrid message (cells ≥ 65 occupied, 0 to 64 free, negative unknown;
/// the origin's rotation must be zero; at most [`MAX_GRID_CELLS`] cells).
pub fn grid_from_ros(msg: &nav_msgs::OccupancyGrid) -> Result<OccupancyGrid, RosError> {
    let (w, h) = (msg.info.width as usize, msg.info.height as usize);
    let n = w.checked_mul(h).filter(|&n| n > 0 && n <= MAX_GRID_CELLS);
    let Some(n) = n else {
        return Err(RosError::invalid("OccupancyGrid", format!("{w}×{h} cells (1 to {MAX_GRID_CELLS})")));
    };
    if msg.data.len() != n {
        return Err(RosError::invalid("OccupancyGrid", format!("{} cells of data for {w}×{h}", msg.data.len())));
    }
    // The f64 nearest the f32's shortest decimal form (0.05f32 → 0.05, not 0.0500000007).
    let resolution_m = msg.info.resolution.to_string().parse::<f64>().unwrap_or(f64::NAN);
    if !(resolution_m.is_finite() && resolution_m > 0.0) {
        return Err(RosError::invalid("OccupancyGrid", format!("resolution {resolution_m}")));
    }
    if quaternion_yaw(&msg.info.origin.orientation).abs() > 1e-6 {
        return Err(RosError::invalid("OccupancyGrid", "a rotated origin is not supported"));
    }
    let mut grid = OccupancyGrid::new(w, h, resolution_m, (msg.info.origin.position.x, msg.info.origin.position.y));
    grid.cells = msg
        .data
        .iter()
        .map(|&v| match v {
            v if v < 0 => Cell::Unknown,
            v if v >= 65 => Cell::Occupied,
            _ => Cell::Free,
        })
        .collect();
    Ok(grid)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scan_round_trip_keeps_geometry_and_ranges() {
        let scan = LaserScan {
            angle_min_rad: -1.0,
            angle_increment_rad: 0.5,
            ranges_m: vec![1.0, 2.5, f64::NAN, 4.0, 0.25],
            range_min_m: 0.02,
            range_max_m: 12.0,
        };
        let msg = scan_to_ros(&scan, "laser", 3.25, 0.1);
        assert!((msg.angle_max - 1.0).abs() < 1e-6);
        assert_eq!(msg.header.stamp.secs, 3);
        assert_eq!(msg.header.stamp.nsecs, 250_000_000);
        let back = scan_from_ros(&msg).unwrap();
        assert_eq!(back.ranges_m.len(), 5);
        assert!(back.ranges_m[2].is_nan());
        assert!((back.ranges_m[1] - 2.5).abs() < 1e-6);
        assert!((back.angle_increment_rad - 0.5).abs() < 1e-6);
    }

    #[test]
    fn image_encodings_and_bounds() {
        let mut img = RgbImage::new(3, 2);
        img.put_pixel(1, 1, image::Rgb([10, 20, 30]));
        let msg = rgb_to_image(&img, "camera", 0.0);
        assert_eq!(image_to_rgb(&msg).unwrap(), img);
        let mut bgr = msg.clone();
        bgr.encoding = "bgr8".into();
        assert_eq!(image_to_rgb(&bgr).unwrap().get_pixel(1, 1).0, [30, 20, 10]);
        // Padded rows (step longer than a row).
        let padded = sensor_msgs::Image {
            step: 12,
            data: (0..24).map(|i| i as u8).collect(),
            encoding: "rgb8".into(),
            width: 3,
            height: 2,
            ..Default::default()
        };
        assert_eq!(image_to_rgb(&padded).unwrap().get_pixel(0, 1).0, [12, 13, 14]);
        let mut short = msg.clone();
        short.data.truncate(10);
        assert!(matches!(image_to_rgb(&short), Err(RosError::Invalid { .. })));
        // A packed rgb8 message becomes the picture as it is; a padded one is converted.
        assert_eq!(image_into_rgb(msg.clone()).unwrap(), img);
        assert_eq!(image_into_rgb(padded).unwrap().get_pixel(0, 1).0, [12, 13, 14]);
        assert_eq!(image_into_rgb(rgb_into_image(img.clone(), "camera", 0.0)).unwrap(), img);
        let mut odd = msg;
        odd.encoding = "16UC1".into();
        assert!(matches!(image_to_rgb(&odd), Err(RosError::Encoding(_))));
    }

    #[test]
    fn grid_round_trip() {
        let mut grid = OccupancyGrid::new(4, 3, 0.05, (-1.0, 2.0));
        grid.set(1, 2, Cell::Occupied);
        grid.set(3, 0, Cell::Unknown);
        let msg = grid_to_ros(&grid, "map", 0.0);
        assert_eq!(msg.data[2 * 4 + 1], 100);
        assert_eq!(msg.data[3], -1);
        assert_eq!(grid_from_ros(&msg).unwrap(), grid);
        let mut bad = msg;
        bad.data.pop();
        assert!(grid_from_ros(&bad).is_err());
    }

    #[test]
    fn quaternion_of_yaw() {
        for yaw in [-3.0, -0.5, 0.0, 1.2, 3.1] {
            assert!((quaternion_yaw(&yaw_quaternion(yaw)) - yaw).abs() < 1e-9);
        }
    }
}
