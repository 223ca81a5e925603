//! LD19 LiDAR packets (230400 baud, 8N1): 47 bytes each.
//!
//! | bytes | field |
//! |---|---|
//! | 0 | header 0x54 |
//! | 1 | ver/len 0x2C (12 points) |
//! | 2–3 | rotation speed, degrees/s, little-endian |
//! | 4–5 | start angle, 0.01°, LE |
//! | 6–41 | 12 × (distance mm u16 LE, intensity u8) |
//! | 42–43 | end angle, 0.01°, LE |
//! | 44–45 | timestamp, ms, LE (wraps at 30000) |
//! | 46 | CRC-8 (polynomial 0x4D, MSB first, initial 0) of bytes 0–45 |

/// Packet length, bytes.
pub const PACKET_LEN: usize = 47;
/// Header byte.
pub const HEADER: u8 = 0x54;
/// Version/length byte for 12 points.
pub const VER_LEN: u8 = 0x2C;
/// Points per packet.
pub const POINTS: usize = 12;

const fn crc_table() -> [u8; 256] {
    let mut table = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = i as u8;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 0x80 != 0 { (crc << 1) ^ 0x4D } else { crc << 1 };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
}

static CRC_TABLE: [u8; 256] = crc_table();

/// The LD19's CRC-8.
///
/// ```
/// use omobot_drive::protocol::ld19::crc8;
/// assert_eq!(crc8(&[0x01]), 0x4D);
/// assert_eq!(crc8(&[]), 0);
/// ```
pub fn crc8(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0u8, |crc, &b| CRC_TABLE[usize::from(crc ^ b)])
}

/// One measured point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ld19Point {
    /// Distance, mm (0 = no return).
    pub distance_mm: u16,
    /// Return intensity.
    pub intensity: u8,
}

/// One decoded packet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ld19Packet {
    /// Rotation speed, degrees/s.
    pub speed_deg_s: u16,
    /// Start angle, 0.01°.
    pub start_angle_cdeg: u16,
    /// The 12 points.
    pub points: [Ld19Point; POINTS],
    /// End angle, 0.01°.
    pub end_angle_cdeg: u16,
    /// Timestamp, ms.
    pub timestamp_ms: u16,
}

impl Ld19Packet {
    /// Serialises the packet with its CRC.
    pub fn encode(&self) -> [u8; PACKET_LEN] {
        let mut b = [0u8; PACKET_LEN];
        b[0] = HEADER;
        b[1] = VER_LEN;
        b[2..4].copy_from_slice(&self.speed_deg_s.to_le_bytes());
        b[4..6].copy_from_slice(&self.start_angle_cdeg.to_le_bytes());
        for (i, p) in self.points.iter().enumerate() {
            let o = 6 + 3 * i;
            b[o..o + 2].copy_from_slice(&p.distance_mm.to_le_bytes());
            b[o + 2] = p.intensity;
        }
        b[42..44].copy_from_slice(&self.end_angle_cdeg.to_le_bytes());
        b[44..46].copy_from_slice(&self.timestamp_ms.to_le_bytes());
        b[46] = crc8(&b[..46]);
        b
    }

    fn decode(b: &[u8]) -> Self {
        let u16_at = |o: usize| u16::from_le_bytes([b[o], b[o + 1]]);
        let mut points = [Ld19Point { distance_mm: 0, intensity: 0 }; POINTS];
        for (i, p) in points.iter_mut().enumerate() {
            let o = 6 + 3 * i;
            *p = Ld19Point { distance_mm: u16_at(o), intensity: b[o + 2] };
        }
        Self { speed_deg_s: u16_at(2), start_angle_cdeg: u16_at(4), points, end_angle_cdeg: u16_at(42), timestamp_ms: u16_at(44) }
    }

    /// Each point's angle, radians in [0, 2π): evenly spaced from start to end angle (across 360° when it wraps).
    pub fn angles_rad(&self) -> [f64; POINTS] {
        let start = f64::from(self.start_angle_cdeg) / 100.0;
        let mut end = f64::from(self.end_angle_cdeg) / 100.0;
        if end < start {
            end += 360.0;
        }
        let step = (end - start) / (POINTS - 1) as f64;
        std::array::from_fn(|i| ((start + step * i as f64) % 360.0).to_radians())
    }
}

/// Problems seen in the stream; decoding goes on after each.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Ld19Error {
    /// Bytes skipped while looking for a header.
    #[error("LD19: skipped {0} bytes of garbage")]
    Garbage(usize),
    /// A header whose packet failed its CRC.
    #[error("LD19: CRC mismatch (got {got:#04x}, computed {computed:#04x})")]
    Crc {
        /// CRC byte received.
        got: u8,
        /// CRC computed.
        computed: u8,
    },
}

/// Streaming decoder.
#[derive(Debug, Clone, Default)]
pub struct Ld19Decoder {
    buf: Vec<u8>,
}

impl Ld19Decoder {
    /// Feeds bytes; returns the packets and errors they complete, in order.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Result<Ld19Packet, Ld19Error>> {
        self.buf.extend_from_slice(bytes);
        let mut out = Vec::new();
        let mut pos = 0;
        let mut skipped = 0;
        while pos < self.buf.len() {
            if self.buf[pos] != HEADER || (pos + 1 < self.buf.len() && self.buf[pos + 1] != VER_LEN) {
                pos += 1;
                skipped += 1;
                continue;
            }
            if self.buf.len() - pos < PACKET_LEN {
                break;
            }
            let packet = &self.buf[pos..pos + PACKET_LEN];
            let computed = crc8(&packet[..46]);
            if computed == packet[46] {
                if skipped > 0 {
                    out.push(Err(Ld19Error::Garbage(skipped)));
                    skipped = 0;
                }
                out.push(Ok(Ld19Packet::decode(packet)));
                pos += PACKET_LEN;
            } else {
                if skipped > 0 {
                    out.push(Err(Ld19Error::Garbage(skipped)));
                    skipped = 0;
                }
                out.push(Err(Ld19Error::Crc { got: packet[46], computed }));
                pos += 1;
            }
        }
        if skipped > 0 {
            out.push(Err(Ld19Error::Garbage(skipped)));
        }
        self.buf.drain(..pos);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn packet(seed: u16) -> Ld19Packet {
        Ld19Packet {
            speed_deg_s: 3600 + seed % 10,
            start_angle_cdeg: (seed.wrapping_mul(97)) % 36000,
            points: std::array::from_fn(|i| Ld19Point {
                distance_mm: seed.wrapping_add(i as u16 * 13),
                intensity: (seed as u8).wrapping_add(i as u8),
            }),
            end_angle_cdeg: (seed.wrapping_mul(97).wrapping_add(800)) % 36000,
            timestamp_ms: seed % 30000,
        }
    }

    #[test]
    fn round_trip_and_angles() {
        let p = packet(1234);
        let mut d = Ld19Decoder::default();
        assert_eq!(d.push(&p.encode()), vec![Ok(p.clone())]);
        let wrap = Ld19Packet { start_angle_cdeg: 35900, end_angle_cdeg: 900, ..p };
        let a = wrap.angles_rad();
        assert!((a[0] - 359f64.to_radians()).abs() < 1e-9 && (a[11] - 9f64.to_radians()).abs() < 1e-9);
    }

    #[test]
    fn corrupted_packet_is_reported_and_next_one_recovered() {
        let mut bytes = packet(1).encode().to_vec();
        bytes[10] ^= 0xFF;
        bytes.extend_from_slice(&packet(2).encode());
        let out = Ld19Decoder::default().push(&bytes);
        assert!(out.iter().any(|r| matches!(r, Err(Ld19Error::Crc { .. }))));
        assert_eq!(out.iter().filter_map(|r| r.as_ref().ok()).collect::<Vec<_>>(), vec![&packet(2)]);
    }

    proptest! {
        /// Valid packets mixed with garbage (that holds no header byte) are all recovered, in
        /// order, whatever the chunking of the stream.
        #[test]
        fn recovers_every_packet_through_garbage(
            seeds in proptest::collection::vec(any::<u16>(), 1..15),
            garbage in proptest::collection::vec(proptest::collection::vec(any::<u8>().prop_filter("no header", |b| *b != HEADER), 0..80), 1..15),
            chunk in 1usize..64,
        ) {
            let mut stream = Vec::new();
            for (i, s) in seeds.iter().enumerate() {
                stream.extend_from_slice(&garbage[i % garbage.len()]);
                stream.extend_from_slice(&packet(*s).encode());
            }
            let mut d = Ld19Decoder::default();
            let mut got = Vec::new();
            for c in stream.chunks(chunk) {
                got.extend(d.push(c).into_iter().filter_map(Result::ok));
            }
            let want: Vec<_> = seeds.iter().map(|s| packet(*s)).collect();
            prop_assert_eq!(got, want);
        }

        /// Arbitrary bytes never panic, and whatever decodes passed its CRC.
        #[test]
        fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
            let mut d = Ld19Decoder::default();
            for r in d.push(&bytes).into_iter().flatten() {
                let enc = r.encode();
                prop_assert_eq!(crc8(&enc[..46]), enc[46]);
            }
        }
    }
}
