//! ROS bag format 2.0 files (<http://wiki.ros.org/Bags/Format/2.0>): a bounded writer
//! (uncompressed chunks, with the connection and chunk indexes `rosbag` reads) and a bounded,
//! streaming reader (uncompressed bags, as `rosbag record` writes by default).

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use roslibrust::RosMessageType;

use crate::error::RosError;

/// Largest bag file written or read, bytes.
pub const MAX_BAG_BYTES: u64 = 4 << 30;
/// Largest record (a chunk or a message) read or written, bytes.
pub const MAX_RECORD_BYTES: usize = 256 << 20;
/// Largest number of messages written to or read from one bag.
pub const MAX_BAG_RECORDS: u64 = 10_000_000;
/// Largest number of connections (topics) in one bag.
pub const MAX_CONNECTIONS: usize = 10_000;
/// Largest record header, bytes.
const MAX_HEADER_BYTES: usize = 1 << 20;
/// A chunk is closed once its data reaches this size, bytes.
const CHUNK_TARGET_BYTES: usize = 768 << 10;
/// The magic line of a version 2.0 bag.
const MAGIC: &[u8] = b"#ROSBAG V2.0\n";
/// The bag header record is padded to this many bytes.
const BAG_HEADER_BYTES: usize = 4096;

/// Record op codes.
mod op {
    pub const MSG_DATA: u8 = 0x02;
    pub const BAG_HEADER: u8 = 0x03;
    pub const INDEX_DATA: u8 = 0x04;
    pub const CHUNK: u8 = 0x05;
    pub const CHUNK_INFO: u8 = 0x06;
    pub const CONNECTION: u8 = 0x07;
}

/// A ROS time as the bag stores it: seconds then nanoseconds, little-endian u32s.
fn time_bytes(t_s: f64) -> [u8; 8] {
    let stamp = crate::convert::stamp_of(t_s);
    let mut out = [0u8; 8];
    out[..4].copy_from_slice(&(stamp.secs as u32).to_le_bytes());
    out[4..].copy_from_slice(&(stamp.nsecs as u32).to_le_bytes());
    out
}

/// Seconds of a stored time.
fn time_of(bytes: &[u8]) -> Option<f64> {
    let secs = u32::from_le_bytes(bytes.get(..4)?.try_into().ok()?);
    let nsecs = u32::from_le_bytes(bytes.get(4..8)?.try_into().ok()?);
    Some(f64::from(secs) + f64::from(nsecs) * 1e-9)
}

/// A record header of `fields` (name, value).
fn header_bytes(fields: &[(&str, &[u8])]) -> Vec<u8> {
    let mut out = Vec::new();
    for (name, value) in fields {
        out.extend_from_slice(&((name.len() + 1 + value.len()) as u32).to_le_bytes());
        out.extend_from_slice(name.as_bytes());
        out.push(b'=');
        out.extend_from_slice(value);
    }
    out
}

/// A whole record: header length, header, data length, data.
fn record_bytes(fields: &[(&str, &[u8])], data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    append_record(&mut out, fields, data);
    out
}

/// Appends a whole record to `out` (no intermediate buffer).
fn append_record(out: &mut Vec<u8>, fields: &[(&str, &[u8])], data: &[u8]) {
    let header_len: usize = fields.iter().map(|(name, value)| 4 + name.len() + 1 + value.len()).sum();
    out.reserve(8 + header_len + data.len());
    out.extend_from_slice(&(header_len as u32).to_le_bytes());
    for (name, value) in fields {
        out.extend_from_slice(&((name.len() + 1 + value.len()) as u32).to_le_bytes());
        out.extend_from_slice(name.as_bytes());
        out.push(b'=');
        out.extend_from_slice(value);
    }
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
}

/// One connection (topic + type) of a bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connection {
    /// The topic.
    pub topic: String,
    /// The message type (`sensor_msgs/LaserScan`).
    pub type_name: String,
    /// The type's MD5 sum.
    pub md5sum: String,
    /// The full message definition.
    pub definition: String,
    /// Whether the publisher was latched.
    pub latching: bool,
}

impl Connection {
    /// The connection header (the data of a connection record).
    fn header(&self) -> Vec<u8> {
        let mut fields: Vec<(&str, &[u8])> = vec![
            ("topic", self.topic.as_bytes()),
            ("type", self.type_name.as_bytes()),
            ("md5sum", self.md5sum.as_bytes()),
            ("message_definition", self.definition.as_bytes()),
            ("callerid", b"/omobot"),
        ];
        if self.latching {
            fields.push(("latching", b"1"));
        }
        header_bytes(&fields)
    }

    /// The connection record of connection `id`.
    fn record(&self, id: u32) -> Vec<u8> {
        record_bytes(&[("op", &[op::CONNECTION]), ("conn", &id.to_le_bytes()), ("topic", self.topic.as_bytes())], &self.header())
    }
}

/// A chunk's summary, written in the index at the end of the file.
struct ChunkInfo {
    pos: u64,
    start_s: f64,
    end_s: f64,
    counts: Vec<(u32, u32)>,
}

/// Writes a ROS bag 2.0 file.
pub struct BagWriter {
    path: PathBuf,
    out: BufWriter<File>,
    pos: u64,
    connections: Vec<Connection>,
    ids: HashMap<String, u32>,
    chunk: Vec<u8>,
    chunk_conns: Vec<u32>,
    chunk_index: HashMap<u32, Vec<(f64, u32)>>,
    chunk_times: Option<(f64, f64)>,
    chunks: Vec<ChunkInfo>,
    messages: u64,
    /// The serialiser's buffer, reused from message to message.
    scratch: Vec<u8>,
}

impl std::fmt::Debug for BagWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagWriter").field("path", &self.path).field("messages", &self.messages).finish_non_exhaustive()
    }
}

impl BagWriter {
    /// Creates (or truncates) a bag file.
    pub fn create(path: &Path) -> Result<Self, RosError> {
        let io = |source| RosError::Io { path: path.to_path_buf(), source };
        let file = File::create(path).map_err(io)?;
        let mut writer = Self {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
            pos: 0,
            connections: Vec::new(),
            ids: HashMap::new(),
            chunk: Vec::new(),
            chunk_conns: Vec::new(),
            chunk_index: HashMap::new(),
            chunk_times: None,
            chunks: Vec::new(),
            messages: 0,
            scratch: Vec::new(),
        };
        writer.put(MAGIC)?;
        let header = writer.bag_header(0, 0, 0);
        writer.put(&header)?;
        Ok(writer)
    }

    /// The bag header record (padded to [`BAG_HEADER_BYTES`]).
    fn bag_header(&self, index_pos: u64, conn_count: u32, chunk_count: u32) -> Vec<u8> {
        let header = header_bytes(&[
            ("op", &[op::BAG_HEADER]),
            ("index_pos", &index_pos.to_le_bytes()),
            ("conn_count", &conn_count.to_le_bytes()),
            ("chunk_count", &chunk_count.to_le_bytes()),
        ]);
        let padding = vec![b' '; BAG_HEADER_BYTES - 8 - header.len()];
        let mut out = Vec::with_capacity(BAG_HEADER_BYTES);
        out.extend_from_slice(&(header.len() as u32).to_le_bytes());
        out.extend_from_slice(&header);
        out.extend_from_slice(&(padding.len() as u32).to_le_bytes());
        out.extend_from_slice(&padding);
        out
    }

    /// Writes bytes at the end of the file.
    fn put(&mut self, bytes: &[u8]) -> Result<(), RosError> {
        if self.pos + bytes.len() as u64 > MAX_BAG_BYTES {
            return Err(RosError::Bag(format!("{} would exceed {MAX_BAG_BYTES} bytes", self.path.display())));
        }
        self.out.write_all(bytes).map_err(|source| RosError::Io { path: self.path.clone(), source })?;
        self.pos += bytes.len() as u64;
        Ok(())
    }

    /// Writes one typed message on `topic` at `t_s` (seconds since the epoch).
    pub fn write<T: RosMessageType>(&mut self, topic: &str, t_s: f64, message: &T) -> Result<(), RosError> {
        self.write_typed(topic, t_s, message, false)
    }

    /// Writes one typed message of a latched topic (a map): `rosbag play` latches it again.
    pub fn write_latched<T: RosMessageType>(&mut self, topic: &str, t_s: f64, message: &T) -> Result<(), RosError> {
        self.write_typed(topic, t_s, message, true)
    }

    /// Serialises `message` into the reused buffer and writes it; the connection is built once
    /// per topic.
    fn write_typed<T: RosMessageType>(&mut self, topic: &str, t_s: f64, message: &T, latching: bool) -> Result<(), RosError> {
        let d = &T::DESCRIPTION;
        let mut data = std::mem::take(&mut self.scratch);
        data.clear();
        let written = roslibrust_serde_rosmsg::to_writer_skip_length(&mut data, message)
            .map_err(|source| RosError::Serde { type_name: d.ros_type_name, source: source.into() });
        let result = written.and_then(|()| {
            let body = data.as_slice();
            match self.ids.get(topic) {
                Some(&id) => self.write_message(id, t_s, body),
                None => {
                    let connection = Connection {
                        topic: topic.to_string(),
                        type_name: d.ros_type_name.to_string(),
                        md5sum: d.md5sum.to_string(),
                        definition: d.definition.to_string(),
                        latching,
                    };
                    self.write_raw(&connection, t_s, body)
                }
            }
        });
        self.scratch = data;
        result
    }

    /// Writes one serialised message (ROS 1 wire format without the length prefix) of `connection`.
    /// A topic keeps the connection it was first written with.
    pub fn write_raw(&mut self, connection: &Connection, t_s: f64, data: &[u8]) -> Result<(), RosError> {
        let id = match self.ids.get(&connection.topic) {
            Some(&id) => id,
            None => {
                if self.connections.len() >= MAX_CONNECTIONS {
                    return Err(RosError::Bag(format!("more than {MAX_CONNECTIONS} topics")));
                }
                let id = self.connections.len() as u32;
                self.ids.insert(connection.topic.clone(), id);
                self.connections.push(connection.clone());
                id
            }
        };
        self.write_message(id, t_s, data)
    }

    /// Appends a message of connection `id` to the open chunk (its connection record first, once
    /// per chunk), closing the chunk when it is full.
    fn write_message(&mut self, id: u32, t_s: f64, data: &[u8]) -> Result<(), RosError> {
        if data.len() > MAX_RECORD_BYTES {
            return Err(RosError::Bag(format!("a {}-byte message exceeds {MAX_RECORD_BYTES} bytes", data.len())));
        }
        if self.messages >= MAX_BAG_RECORDS {
            return Err(RosError::Bag(format!("more than {MAX_BAG_RECORDS} messages")));
        }
        if !self.chunk_conns.contains(&id) {
            self.chunk_conns.push(id);
            let record = self.connections[id as usize].record(id);
            self.chunk.extend_from_slice(&record);
        }
        let offset = self.chunk.len() as u32;
        append_record(&mut self.chunk, &[("op", &[op::MSG_DATA]), ("conn", &id.to_le_bytes()), ("time", &time_bytes(t_s))], data);
        self.chunk_index.entry(id).or_default().push((t_s, offset));
        self.chunk_times = Some(match self.chunk_times {
            Some((a, b)) => (a.min(t_s), b.max(t_s)),
            None => (t_s, t_s),
        });
        self.messages += 1;
        if self.chunk.len() >= CHUNK_TARGET_BYTES {
            self.flush_chunk()?;
        }
        Ok(())
    }

    /// Number of messages written so far.
    pub fn message_count(&self) -> u64 {
        self.messages
    }

    /// Writes the open chunk and its index records.
    fn flush_chunk(&mut self) -> Result<(), RosError> {
        let Some((start_s, end_s)) = self.chunk_times.take() else {
            return Ok(());
        };
        let pos = self.pos;
        let chunk = std::mem::take(&mut self.chunk);
        let record = record_bytes(&[("op", &[op::CHUNK]), ("compression", b"none"), ("size", &(chunk.len() as u32).to_le_bytes())], &chunk);
        self.put(&record)?;
        let mut counts = Vec::new();
        for id in std::mem::take(&mut self.chunk_conns) {
            let entries = self.chunk_index.remove(&id).unwrap_or_default();
            let mut data = Vec::with_capacity(entries.len() * 12);
            for (t_s, offset) in &entries {
                data.extend_from_slice(&time_bytes(*t_s));
                data.extend_from_slice(&offset.to_le_bytes());
            }
            let count = entries.len() as u32;
            let record = record_bytes(
                &[("op", &[op::INDEX_DATA]), ("ver", &1u32.to_le_bytes()), ("conn", &id.to_le_bytes()), ("count", &count.to_le_bytes())],
                &data,
            );
            self.put(&record)?;
            counts.push((id, count));
        }
        self.chunks.push(ChunkInfo { pos, start_s, end_s, counts });
        Ok(())
    }

    /// Closes the last chunk, writes the index and the final bag header, and returns the number
    /// of messages written.
    pub fn finish(mut self) -> Result<u64, RosError> {
        self.flush_chunk()?;
        let index_pos = self.pos;
        for id in 0..self.connections.len() {
            let record = self.connections[id].record(id as u32);
            self.put(&record)?;
        }
        for i in 0..self.chunks.len() {
            let info = &self.chunks[i];
            let mut data = Vec::new();
            for (id, count) in &info.counts {
                data.extend_from_slice(&id.to_le_bytes());
                data.extend_from_slice(&count.to_le_bytes());
            }
            let record = record_bytes(
                &[
                    ("op", &[op::CHUNK_INFO]),
                    ("ver", &1u32.to_le_bytes()),
                    ("chunk_pos", &info.pos.to_le_bytes()),
                    ("start_time", &time_bytes(info.start_s)),
                    ("end_time", &time_bytes(info.end_s)),
                    ("count", &(info.counts.len() as u32).to_le_bytes()),
                ],
                &data,
            );
            self.put(&record)?;
        }
        let header = self.bag_header(index_pos, self.connections.len() as u32, self.chunks.len() as u32);
        let io = |source| RosError::Io { path: self.path.clone(), source };
        self.out.seek(SeekFrom::Start(MAGIC.len() as u64)).map_err(io)?;
        self.out.write_all(&header).map_err(io)?;
        self.out.flush().map_err(io)?;
        Ok(self.messages)
    }
}

/// One message read from a bag.
#[derive(Debug, Clone)]
pub struct BagMessage {
    /// Its connection (topic, type), shared by the messages of the connection.
    pub connection: std::sync::Arc<Connection>,
    /// Receive time, seconds since the epoch.
    pub t_s: f64,
    /// The serialised message (ROS 1 wire format without the length prefix).
    pub data: Vec<u8>,
}

impl BagMessage {
    /// The message decoded as `T` (its type name must be `T`'s).
    pub fn decode<T: RosMessageType>(&self) -> Result<T, RosError> {
        let d = &T::DESCRIPTION;
        if self.connection.type_name != d.ros_type_name {
            return Err(RosError::Bag(format!("{} carries {}, not {}", self.connection.topic, self.connection.type_name, d.ros_type_name)));
        }
        if self.connection.md5sum != "*" && !d.md5sum.is_empty() && self.connection.md5sum != d.md5sum {
            return Err(RosError::Bag(format!("{}: MD5 {} differs from {}", self.connection.topic, self.connection.md5sum, d.md5sum)));
        }
        roslibrust_serde_rosmsg::from_slice_known_length(&self.data, self.data.len() as u32)
            .map_err(|source| RosError::Serde { type_name: d.ros_type_name, source: source.into() })
    }
}

/// The fields of a record header.
struct Fields(Vec<(String, Vec<u8>)>);

impl Fields {
    /// Parses a record header.
    fn parse(bytes: &[u8]) -> Result<Self, RosError> {
        let mut fields = Vec::new();
        let mut rest = bytes;
        while !rest.is_empty() {
            let len = rest.get(..4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
            let field = len.and_then(|len| rest.get(4..4 + len)).ok_or_else(|| RosError::Bag("truncated header field".into()))?;
            let eq = field.iter().position(|&b| b == b'=').ok_or_else(|| RosError::Bag("header field without '='".into()))?;
            fields.push((String::from_utf8_lossy(&field[..eq]).into_owned(), field[eq + 1..].to_vec()));
            rest = &rest[4 + field.len()..];
        }
        Ok(Self(fields))
    }

    /// A field's value.
    fn get(&self, name: &str) -> Option<&[u8]> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_slice())
    }

    /// A required field's value.
    fn need(&self, name: &str) -> Result<&[u8], RosError> {
        self.get(name).ok_or_else(|| RosError::Bag(format!("record without a {name} field")))
    }

    /// A u32 field.
    fn u32(&self, name: &str) -> Result<u32, RosError> {
        let v = self.need(name)?;
        v.try_into().map(u32::from_le_bytes).map_err(|_| RosError::Bag(format!("field {name} is not 4 bytes")))
    }

    /// A text field.
    fn text(&self, name: &str) -> Result<String, RosError> {
        Ok(String::from_utf8_lossy(self.need(name)?).into_owned())
    }

    /// The op code.
    fn op(&self) -> Result<u8, RosError> {
        match self.need("op")? {
            [code] => Ok(*code),
            _ => Err(RosError::Bag("op field is not one byte".into())),
        }
    }
}

/// Reads one record (header, data) from `bytes` at `pos`, returning the position after it.
fn record_at(bytes: &[u8], pos: usize) -> Result<(Fields, &[u8], usize), RosError> {
    let bad = || RosError::Bag("truncated record inside a chunk".into());
    let u32_at = |p: usize| bytes.get(p..p + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    let hlen = u32_at(pos).ok_or_else(bad)?;
    let header = bytes.get(pos + 4..pos + 4 + hlen).ok_or_else(bad)?;
    let dlen = u32_at(pos + 4 + hlen).ok_or_else(bad)?;
    let start = pos + 8 + hlen;
    let data = bytes.get(start..start + dlen).ok_or_else(bad)?;
    Ok((Fields::parse(header)?, data, start + dlen))
}

/// Reads a ROS bag 2.0 file message by message, in file order.
pub struct BagReader {
    path: PathBuf,
    input: BufReader<File>,
    connections: HashMap<u32, std::sync::Arc<Connection>>,
    chunk: Vec<u8>,
    chunk_pos: usize,
    read: u64,
    file_bytes: u64,
}

impl std::fmt::Debug for BagReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagReader").field("path", &self.path).field("read", &self.read).finish_non_exhaustive()
    }
}

impl BagReader {
    /// Opens a bag (at most [`MAX_BAG_BYTES`]) and checks its magic line.
    pub fn open(path: &Path) -> Result<Self, RosError> {
        let io = |source| RosError::Io { path: path.to_path_buf(), source };
        let not_a_bag = |source| RosError::BagFile { path: path.to_path_buf(), source };
        // A regular file within the bound, checked before opening (a FIFO would block the open).
        omobot_core::regular_file_size(path, MAX_BAG_BYTES).map_err(not_a_bag)?;
        let file = File::open(path).map_err(io)?;
        let file_bytes = file.metadata().map_err(io)?.len();
        if file_bytes > MAX_BAG_BYTES {
            return Err(RosError::Bag(format!("{} is {file_bytes} bytes (at most {MAX_BAG_BYTES})", path.display())));
        }
        let mut input = BufReader::new(file);
        let mut magic = [0u8; 13];
        input.read_exact(&mut magic).map_err(io)?;
        if magic != MAGIC {
            return Err(RosError::Bag(format!("{} is not a ROS bag 2.0 file", path.display())));
        }
        Ok(Self { path: path.to_path_buf(), input, connections: HashMap::new(), chunk: Vec::new(), chunk_pos: 0, read: 0, file_bytes })
    }

    /// Reads the next top-level record, `None` at the end of the file.
    fn next_record(&mut self) -> Result<Option<(Fields, Vec<u8>)>, RosError> {
        let path = self.path.clone();
        let io = |source| RosError::Io { path: path.clone(), source };
        let mut len = [0u8; 4];
        match self.input.read_exact(&mut len) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(None),
            Err(e) => return Err(io(e)),
        }
        let hlen = u32::from_le_bytes(len) as usize;
        if hlen > MAX_HEADER_BYTES {
            return Err(RosError::Bag(format!("a {hlen}-byte record header")));
        }
        let mut header = vec![0u8; hlen];
        self.input.read_exact(&mut header).map_err(io)?;
        self.input.read_exact(&mut len).map_err(io)?;
        let dlen = u32::from_le_bytes(len) as usize;
        let fields = Fields::parse(&header)?;
        let keep = matches!(fields.op()?, op::CHUNK | op::CONNECTION | op::MSG_DATA);
        if !keep {
            self.input.seek_relative(dlen as i64).map_err(io)?;
            return Ok(Some((fields, Vec::new())));
        }
        if dlen > MAX_RECORD_BYTES || dlen as u64 > self.file_bytes {
            return Err(RosError::Bag(format!("a {dlen}-byte record (at most {MAX_RECORD_BYTES})")));
        }
        let mut data = vec![0u8; dlen];
        self.input.read_exact(&mut data).map_err(io)?;
        Ok(Some((fields, data)))
    }

    /// Registers a connection record.
    fn connection(&mut self, fields: &Fields, data: &[u8]) -> Result<(), RosError> {
        let id = fields.u32("conn")?;
        if !self.connections.contains_key(&id) {
            if self.connections.len() >= MAX_CONNECTIONS {
                return Err(RosError::Bag(format!("more than {MAX_CONNECTIONS} connections")));
            }
            let header = Fields::parse(data)?;
            let connection = Connection {
                topic: fields.text("topic")?,
                type_name: header.text("type")?,
                md5sum: header.text("md5sum")?,
                definition: header.get("message_definition").map(|d| String::from_utf8_lossy(d).into_owned()).unwrap_or_default(),
                latching: header.get("latching") == Some(b"1"),
            };
            self.connections.insert(id, std::sync::Arc::new(connection));
        }
        Ok(())
    }

    /// A message of a message data record.
    fn message(&self, fields: &Fields, data: &[u8]) -> Result<BagMessage, RosError> {
        let id = fields.u32("conn")?;
        let connection = self.connections.get(&id).ok_or_else(|| RosError::Bag(format!("message of unknown connection {id}")))?;
        let t_s = time_of(fields.need("time")?).ok_or_else(|| RosError::Bag("time field is not 8 bytes".into()))?;
        Ok(BagMessage { connection: std::sync::Arc::clone(connection), t_s, data: data.to_vec() })
    }

    /// The next message, `None` at the end of the bag (at most [`MAX_BAG_RECORDS`]).
    pub fn next_message(&mut self) -> Result<Option<BagMessage>, RosError> {
        loop {
            while self.chunk_pos < self.chunk.len() {
                let chunk = std::mem::take(&mut self.chunk);
                let result = self.chunk_record(&chunk);
                self.chunk = chunk;
                if let Some(message) = result? {
                    return self.count(message).map(Some);
                }
            }
            let Some((fields, data)) = self.next_record()? else {
                return Ok(None);
            };
            match fields.op()? {
                op::CHUNK => {
                    let compression = fields.text("compression")?;
                    if compression != "none" {
                        return Err(RosError::Bag(format!("{compression} chunks are not supported (re-save with `rosbag decompress`)")));
                    }
                    self.chunk = data;
                    self.chunk_pos = 0;
                }
                op::CONNECTION => self.connection(&fields, &data)?,
                op::MSG_DATA => {
                    let message = self.message(&fields, &data)?;
                    return self.count(message).map(Some);
                }
                _ => {}
            }
        }
    }

    /// Reads the record of the open chunk at `chunk_pos`: a message, or `None` for a connection.
    fn chunk_record(&mut self, chunk: &[u8]) -> Result<Option<BagMessage>, RosError> {
        let (fields, data, next) = record_at(chunk, self.chunk_pos)?;
        self.chunk_pos = next;
        match fields.op()? {
            op::CONNECTION => self.connection(&fields, data).map(|()| None),
            op::MSG_DATA => self.message(&fields, data).map(Some),
            _ => Ok(None),
        }
    }

    /// Counts a message against [`MAX_BAG_RECORDS`].
    fn count(&mut self, message: BagMessage) -> Result<BagMessage, RosError> {
        self.read += 1;
        if self.read > MAX_BAG_RECORDS {
            return Err(RosError::Bag(format!("more than {MAX_BAG_RECORDS} messages")));
        }
        Ok(message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::std_msgs;

    #[test]
    fn written_bag_reads_back_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.bag");
        let mut bag = BagWriter::create(&path).unwrap();
        for i in 0..3000 {
            let text = std_msgs::String { data: format!("message {i} {}", "x".repeat(400)) };
            bag.write(if i % 2 == 0 { "/even" } else { "/odd" }, 100.0 + f64::from(i) * 0.1, &text).unwrap();
        }
        assert_eq!(bag.finish().unwrap(), 3000);
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.starts_with(MAGIC));
        let u32_at = |p: usize| u32::from_le_bytes(bytes[p..p + 4].try_into().unwrap()) as usize;
        let hlen = u32_at(MAGIC.len());
        let dlen = u32_at(MAGIC.len() + 4 + hlen);
        assert_eq!(8 + hlen + dlen, BAG_HEADER_BYTES, "the bag header record is padded to 4096 bytes");
        let mut reader = BagReader::open(&path).unwrap();
        let mut n = 0;
        while let Some(m) = reader.next_message().unwrap() {
            let text: std_msgs::String = m.decode().unwrap();
            assert!(text.data.starts_with(&format!("message {n} ")));
            assert_eq!(m.connection.topic, if n % 2 == 0 { "/even" } else { "/odd" });
            assert!((m.t_s - (100.0 + f64::from(n) * 0.1)).abs() < 1e-6);
            n += 1;
        }
        assert_eq!(n, 3000);
    }

    #[test]
    fn rejects_what_is_not_a_bag() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("b.bag");
        std::fs::write(&path, b"#ROSBAG V1.2\nxxxxxxxxxxxxxxxxxx").unwrap();
        assert!(matches!(BagReader::open(&path), Err(RosError::Bag(_))));
    }
}
