//! Fuzzing of omobot-drive's parsers (issue #13): the motor board's command line, the encoder
//! board's sample stream, the LD19 LiDAR packet stream, motor identification CSV logs and the
//! robot's `omobot.yaml`. Each gets arbitrary input and mutations of a valid one — no panic, every
//! error has a message — and, where there is one, its round trip.
//!
//! Cases per property: `PROPTEST_CASES` (default small); `scripts/fuzz.sh MINUTES` runs long.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

#[path = "../../tests/common/mod.rs"]
mod common;
#[path = "../../tests/common/fuzz.rs"]
mod fuzz;

use std::path::Path;

use omobot_drive::protocol::encoder::{EncoderDecoder, EncoderError, EncoderSample, decode_line};
use omobot_drive::protocol::ld19::{self, Ld19Decoder, Ld19Error, Ld19Packet, Ld19Point};
use omobot_drive::protocol::line::{LineEvent, LineSplitter};
use omobot_drive::protocol::motor;
use omobot_drive::{MotorLog, PwmCommand, RobotConfig};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

const DEFAULT_CASES: u32 = 256;

// ---------------------------------------------------------------- motor board command line

const MOTOR_LINES: &[&str] = &["120,-80,255,0\n", "-255,255,0,-1\r\n", "0,0,0,0"];

proptest! {
    #![proptest_config(fuzz::config(DEFAULT_CASES))]

    #[test]
    fn motor_line_arbitrary(s in fuzz::text(MOTOR_LINES, 64)) {
        fuzz::parse("motor::decode", || motor::decode(&s))?;
    }

    #[test]
    fn motor_line_mutated(s in fuzz::mutated_text(MOTOR_LINES.iter().map(|s| (*s).to_owned()).collect())) {
        if let Some(c) = fuzz::parse("motor::decode", || motor::decode(&s))? {
            prop_assert!(c.pwm.iter().all(|v| (-255..=255).contains(v)), "{:?} from {:?}", c, s);
        }
    }

    /// encode → decode gives the command clamped to −255…255.
    #[test]
    fn motor_line_round_trip(pwm in proptest::array::uniform4(any::<i32>())) {
        let line = motor::encode(&PwmCommand { pwm });
        let back = fuzz::no_panic("motor::decode", || motor::decode(&line))?;
        prop_assert_eq!(back, Ok(PwmCommand { pwm: pwm.map(|v| v.clamp(-255, 255)) }));
    }
}

// ---------------------------------------------------------------- encoder board sample stream

/// Feeds `bytes` to a fresh decoder in chunks of the given sizes (cycled), checking each event.
fn decode_encoder(bytes: &[u8], chunks: &[usize]) -> Result<Vec<Result<EncoderSample, EncoderError>>, TestCaseError> {
    let mut d = EncoderDecoder::default();
    let out = fuzz::feed("EncoderDecoder::push", bytes, chunks, |c| d.push(c))?;
    for r in &out {
        match r {
            Ok(s) => prop_assert!(
                s.wheel_speed_mm_s.iter().chain([&s.voltage_raw, &s.current_ma]).all(|v| v.is_finite()),
                "non-finite sample {:?}",
                s
            ),
            Err(e) => fuzz::check_message("EncoderDecoder::push", e)?,
        }
    }
    Ok(out)
}

fn encoder_stream() -> String {
    "12.5,-3,4,5,812,1500\r\n0,0,0,0,790.25,0\n-120.75,118.5,-119,121,805,2210.5\n\n1,2,3,4,5,6\n".to_owned()
}

proptest! {
    #![proptest_config(fuzz::config(DEFAULT_CASES))]

    #[test]
    fn encoder_arbitrary(bytes in fuzz::bytes(4096), chunks in proptest::collection::vec(1usize..300, 1..8)) {
        let whole = decode_encoder(&bytes, &[bytes.len().max(1)])?;
        prop_assert_eq!(decode_encoder(&bytes, &chunks)?, whole);
        let text = String::from_utf8_lossy(&bytes);
        fuzz::parse("encoder::decode_line", || decode_line(&text))?;
    }

    /// A mutated stream decodes to the same events however it is chunked.
    #[test]
    fn encoder_mutated(
        bytes in fuzz::mutated(vec![encoder_stream().into_bytes()]),
        chunks in proptest::collection::vec(1usize..64, 1..8),
    ) {
        let whole = decode_encoder(&bytes, &[bytes.len().max(1)])?;
        prop_assert_eq!(decode_encoder(&bytes, &chunks)?, whole);
        for line in String::from_utf8_lossy(&bytes).lines() {
            fuzz::parse("encoder::decode_line", || decode_line(line))?;
        }
    }

    /// Lines never exceed the splitter's bound and hold no newline; nothing is lost uncounted.
    #[test]
    fn encoder_bounded_lines(bytes in fuzz::bytes(4096), max_len in 1usize..200) {
        let mut s = LineSplitter::new(max_len);
        let events = fuzz::no_panic("LineSplitter::push", || s.push(&bytes))?;
        let newlines = bytes.iter().filter(|b| **b == b'\n').count();
        prop_assert_eq!(events.len(), newlines);
        for e in events {
            match e {
                LineEvent::Line(l) => prop_assert!(l.len() <= max_len && l.is_ascii() && !l.contains('\n'), "{:?}", l),
                LineEvent::Dropped { reason, .. } => prop_assert!(!reason.is_empty()),
            }
        }
    }

    /// Any six finite numbers, written in exponent form, decode to themselves; the board's own
    /// two-decimal lines round-trip through the stream.
    #[test]
    fn encoder_round_trip(
        exact in proptest::array::uniform6(proptest::num::f64::NORMAL | proptest::num::f64::ZERO | proptest::num::f64::SUBNORMAL),
        board in proptest::collection::vec(proptest::array::uniform6(-999_999i32..=999_999), 1..20),
    ) {
        let line = exact.iter().map(|v| format!("{v:e}")).collect::<Vec<_>>().join(",");
        let got = fuzz::no_panic("encoder::decode_line", || decode_line(&line))?;
        let want = EncoderSample { wheel_speed_mm_s: [exact[0], exact[1], exact[2], exact[3]], voltage_raw: exact[4], current_ma: exact[5] };
        prop_assert_eq!(got, Ok(want));

        let values: Vec<[f64; 6]> = board.iter().map(|s| s.map(|v| f64::from(v) / 100.0)).collect();
        let stream: String = values.iter().map(|v| v.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(",") + "\r\n").collect();
        let got = decode_encoder(stream.as_bytes(), &[7])?;
        let want: Vec<_> = values
            .iter()
            .map(|v| Ok(EncoderSample { wheel_speed_mm_s: [v[0], v[1], v[2], v[3]], voltage_raw: v[4], current_ma: v[5] }))
            .collect();
        prop_assert_eq!(got, want);
    }
}

// ---------------------------------------------------------------- LD19 LiDAR packet stream

fn packet_strategy() -> impl Strategy<Value = Ld19Packet> {
    (any::<u16>(), any::<u16>(), proptest::array::uniform12((any::<u16>(), any::<u8>())), any::<u16>(), any::<u16>()).prop_map(
        |(speed_deg_s, start_angle_cdeg, points, end_angle_cdeg, timestamp_ms)| Ld19Packet {
            speed_deg_s,
            start_angle_cdeg,
            points: points.map(|(distance_mm, intensity)| Ld19Point { distance_mm, intensity }),
            end_angle_cdeg,
            timestamp_ms,
        },
    )
}

fn sample_packet(seed: u16) -> Ld19Packet {
    Ld19Packet {
        speed_deg_s: 3600 + seed % 20,
        start_angle_cdeg: seed.wrapping_mul(2400) % 36000,
        points: std::array::from_fn(|i| Ld19Point { distance_mm: 300 + seed.wrapping_mul(37) % 9000 + i as u16, intensity: 200 + i as u8 }),
        end_angle_cdeg: (seed.wrapping_mul(2400) + 800) % 36000,
        timestamp_ms: seed.wrapping_mul(67) % 30000,
    }
}

/// A valid stream: ten packets, the last one wrapping through 0°.
fn ld19_stream() -> Vec<u8> {
    (0..10u16).flat_map(|s| sample_packet(s * 3 + 1).encode()).collect()
}

/// Feeds `bytes` in chunks of the given sizes (cycled); checks every result and returns them.
fn decode_ld19(bytes: &[u8], chunks: &[usize]) -> Result<Vec<Result<Ld19Packet, Ld19Error>>, TestCaseError> {
    let mut d = Ld19Decoder::default();
    let out = fuzz::feed("Ld19Decoder::push", bytes, chunks, |c| d.push(c))?;
    for r in &out {
        match r {
            Ok(p) => {
                // A decoded packet is a CRC-valid 47-byte window of the input: nothing is invented.
                let enc = p.encode();
                prop_assert!(bytes.windows(ld19::PACKET_LEN).any(|w| w == enc), "packet not in the input: {:?}", p);
                let angles = fuzz::no_panic("Ld19Packet::angles_rad", || p.angles_rad())?;
                prop_assert!(angles.iter().all(|a| (0.0..=std::f64::consts::TAU).contains(a)), "angles {:?} of {:?}", angles, p);
            }
            Err(e) => fuzz::check_message("Ld19Decoder::push", e)?,
        }
    }
    Ok(out)
}

/// The packets and CRC errors of a decode (garbage counts depend on chunking; these do not).
fn packets_and_crc(results: Vec<Result<Ld19Packet, Ld19Error>>) -> Vec<Result<Ld19Packet, Ld19Error>> {
    results.into_iter().filter(|r| !matches!(r, Err(Ld19Error::Garbage(_)))).collect()
}

proptest! {
    #![proptest_config(fuzz::config(DEFAULT_CASES))]

    #[test]
    fn ld19_arbitrary(bytes in fuzz::bytes(8192), chunks in proptest::collection::vec(1usize..200, 1..8)) {
        let whole = decode_ld19(&bytes, &[bytes.len().max(1)])?;
        prop_assert_eq!(packets_and_crc(decode_ld19(&bytes, &chunks)?), packets_and_crc(whole));
    }

    /// A mutated stream: same packets and CRC errors however it is chunked; each packet is real.
    #[test]
    fn ld19_mutated(bytes in fuzz::mutated(vec![ld19_stream()]), chunks in proptest::collection::vec(1usize..100, 1..8)) {
        let whole = decode_ld19(&bytes, &[bytes.len().max(1)])?;
        prop_assert_eq!(packets_and_crc(decode_ld19(&bytes, &chunks)?), packets_and_crc(whole));
    }

    /// encode → decode: every packet comes back, in order, through header-free garbage and any chunking.
    #[test]
    fn ld19_round_trip(
        packets in proptest::collection::vec(packet_strategy(), 1..12),
        garbage in proptest::collection::vec(proptest::collection::vec(any::<u8>().prop_filter("no header", |b| *b != ld19::HEADER), 0..60), 1..6),
        chunks in proptest::collection::vec(1usize..100, 1..8),
    ) {
        let mut stream = Vec::new();
        for (i, p) in packets.iter().enumerate() {
            stream.extend_from_slice(&garbage[i % garbage.len()]);
            stream.extend_from_slice(&p.encode());
        }
        let got: Vec<Ld19Packet> = decode_ld19(&stream, &chunks)?.into_iter().filter_map(Result::ok).collect();
        prop_assert_eq!(got, packets);
    }
}

// ---------------------------------------------------------------- motor identification CSV

const LOG_NAME: &str = "fuzz/pwm_angspeed_data.csv";

const MOTOR_LOGS: &[&str] = &[
    "-255.000000,-3.72,-3.89,-3.78,-3.84\n\n   \n-95.000000 ,-2.72,-2.73,-2.94,-2.92\n40,1.1,1.2,1.3,1.4\n",
    "1.44,50,1.38,50,1.37,50,1.40,50\n2.9,120,2.8,121,2.85,119,2.95,120\r\n",
];

fn parse_log(text: &str) -> Result<Option<MotorLog>, TestCaseError> {
    let got = fuzz::no_panic("MotorLog::parse", || MotorLog::parse(text, Path::new(LOG_NAME)))?;
    match got {
        Ok(log) => {
            prop_assert!(!log.samples.is_empty());
            for s in &log.samples {
                prop_assert!(
                    s.pwm.iter().chain(&s.speed_rad_s).all(|v| v.is_finite()) && s.pwm.iter().all(|p| p.abs() <= 255.0),
                    "{:?}",
                    s
                );
            }
            Ok(Some(log))
        }
        Err(e) => {
            fuzz::check_message("MotorLog::parse", &e)?;
            // Messages name the file.
            prop_assert!(e.to_string().contains(LOG_NAME), "error does not name the file: {}", e);
            Ok(None)
        }
    }
}

proptest! {
    #![proptest_config(fuzz::config(DEFAULT_CASES))]

    #[test]
    fn motor_log_arbitrary(s in fuzz::text(MOTOR_LOGS, 400)) {
        parse_log(&s)?;
    }

    #[test]
    fn motor_log_mutated(s in fuzz::mutated_text(MOTOR_LOGS.iter().map(|s| (*s).to_owned()).collect())) {
        parse_log(&s)?;
    }

    /// Samples written as CSV (5-column or 8-column layout) parse back exactly.
    #[test]
    fn motor_log_round_trip(
        rows in proptest::collection::vec((-255i32..=255, proptest::array::uniform4(-1.0e3f64..1.0e3), proptest::array::uniform4(-255i32..=255)), 1..50),
        eight in any::<bool>(),
    ) {
        let mut text = String::new();
        for (pwm, speed, pwms) in &rows {
            let line = if eight {
                (0..4).map(|w| format!("{},{}", speed[w], pwms[w])).collect::<Vec<_>>().join(",")
            } else {
                format!("{pwm}, {}", speed.map(|v| v.to_string()).join(", "))
            };
            text.push_str(&line);
            text.push('\n');
        }
        let log = parse_log(&text)?;
        prop_assert!(log.is_some(), "valid log refused: {:?}", MotorLog::parse(&text, Path::new(LOG_NAME)).err());
        let got: Vec<_> = log.into_iter().flat_map(|l| l.samples).map(|s| (s.pwm, s.speed_rad_s)).collect();
        let want: Vec<_> = rows.iter().map(|(pwm, speed, pwms)| (if eight { pwms.map(f64::from) } else { [f64::from(*pwm); 4] }, *speed)).collect();
        prop_assert_eq!(got, want);
    }
}

// ---------------------------------------------------------------- omobot.yaml

/// An `omobot.yaml` of the robot's shape (with keys this crate ignores, as the robot's file has).
const OMOBOT_YAML: &str = "# Robot's Physical Info
wheel_radius: .0395
wheel_thickness: .0373
wheel_center_x: .0825
wheel_center_y: .1185
lidar_cordinates: [.108, 0, .140]
robot_circular_body_radius: .274
robot_collision_clearance: .066
robot_max_speed_x: .14
robot_max_speed_y: .14
robot_max_speed_w: .7
ap: [-160.0, -146.0, -176.4, -149.1]
bp: [4.39, 4.21, 4.44, 4.29]
an: [-162.8, -170.4, -159.1, -160.3]
bn: [-4.35, -4.51, -4.20, -4.50]
max_pwm: 250
motor_serial_port: /dev/arduinoMot
motor_baud_rate: 115200
encoder_serial_port: \"/dev/ttyTHS1\"
encoder_baud_rate: 57600
lidar_baud_rate: 230400
lidar_detection_range_min: 0.015
lidar_detection_range_max: 12.0
KP: [.1, .1, .1, .1]
";

fn omobot_yaml_samples() -> Vec<String> {
    let mut samples = vec![OMOBOT_YAML.to_owned()];
    // The robot's own file as a second seed, when the third-party data is on this machine.
    if let Some(text) = common::data_dir().and_then(|d| std::fs::read_to_string(d.join("omobot_js/config/omobot.yaml")).ok()) {
        samples.push(text);
    }
    samples
}

fn parse_config(text: &str) -> Result<Option<RobotConfig>, TestCaseError> {
    let c = fuzz::parse("RobotConfig::from_omobot_yaml", || RobotConfig::from_omobot_yaml(text))?;
    if let Some(c) = &c {
        let g = &c.geometry;
        prop_assert!(
            [g.wheel_radius_m, g.half_length_m, g.half_width_m, c.body_radius_m, c.max_speed_w_rad_s]
                .iter()
                .all(|v| v.is_finite() && *v > 0.0)
        );
        prop_assert!((1..=255).contains(&c.max_pwm));
    }
    Ok(c)
}

proptest! {
    #![proptest_config(fuzz::config(DEFAULT_CASES))]

    #[test]
    fn robot_config_arbitrary(s in fuzz::text(&[OMOBOT_YAML], 300)) {
        parse_config(&s)?;
    }

    #[test]
    fn robot_config_mutated(s in fuzz::mutated_text(omobot_yaml_samples())) {
        parse_config(&s)?;
    }

    /// Values written into an `omobot.yaml` are read back exactly.
    #[test]
    fn robot_config_round_trip(
        geometry in proptest::array::uniform8(1.0e-4f64..10.0),
        max_pwm in 1i32..=255,
        calibration in proptest::array::uniform4(proptest::array::uniform4(-500.0f64..500.0)),
        port in "/dev/[a-zA-Z0-9_]{1,12}",
        baud in any::<u32>(),
    ) {
        let keys = [
            "wheel_radius", "wheel_center_x", "wheel_center_y", "robot_circular_body_radius", "robot_collision_clearance",
            "robot_max_speed_x", "robot_max_speed_y", "robot_max_speed_w",
        ];
        let mut text: String = keys.iter().zip(&geometry).map(|(k, v)| format!("{k}: {v}\n")).collect();
        for (k, v) in ["ap", "bp", "an", "bn"].iter().zip(&calibration) {
            text.push_str(&format!("{k}: [{}]\n", v.map(|x| x.to_string()).join(", ")));
        }
        text.push_str(&format!("max_pwm: {max_pwm}\nmotor_serial_port: {port}\nmotor_baud_rate: {baud}\n"));
        let c = parse_config(&text)?;
        prop_assert!(c.is_some(), "valid config refused: {:?}", RobotConfig::from_omobot_yaml(&text).err());
        let c = c.unwrap();
        let g = c.geometry;
        prop_assert_eq!(
            [g.wheel_radius_m, g.half_length_m, g.half_width_m, c.body_radius_m, c.collision_clearance_m, c.max_speed_x_m_s, c.max_speed_y_m_s, c.max_speed_w_rad_s],
            geometry
        );
        prop_assert_eq!((c.max_pwm, c.motor_serial_port.as_str(), c.motor_baud_rate), (max_pwm, port.as_str(), baud));
        let motors = c.motors.unwrap();
        let [ap, bp, an, bn] = calibration;
        for w in 0..4 {
            let m = motors.wheels[w];
            prop_assert_eq!((m.positive.b, m.positive.c, m.negative.b, m.negative.c), (bp[w], ap[w], bn[w], an[w]));
        }
    }
}
