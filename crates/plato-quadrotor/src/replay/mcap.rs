//! A small in-memory MCAP writer (<https://mcap.dev/spec>, version 0):
//! the magic, a Header, Schema, Channel, Message and Metadata records in
//! the data section (unchunked, so no compression and no message index),
//! DataEnd with the data section's CRC-32, then a summary section (the
//! Schema and Channel records again, a Statistics record, a MetadataIndex
//! per metadata record), a SummaryOffset per group, the Footer with the
//! summary's CRC-32, and the magic again.
//!
//! All integers are little-endian; a string is a `u32` byte length and
//! UTF-8 bytes; a map is a `u32` byte length and its entries.

use std::collections::BTreeMap;

/// The 8 bytes that open and close every MCAP file.
pub(crate) const MAGIC: [u8; 8] = [0x89, b'M', b'C', b'A', b'P', b'0', b'\r', b'\n'];

/// Record opcodes of the MCAP specification used here.
pub(crate) mod op {
    /// Header: profile, library.
    pub const HEADER: u8 = 0x01;
    /// Footer: summary start, summary offset start, summary CRC.
    pub const FOOTER: u8 = 0x02;
    /// Schema: id, name, encoding, data.
    pub const SCHEMA: u8 = 0x03;
    /// Channel: id, schema id, topic, message encoding, metadata.
    pub const CHANNEL: u8 = 0x04;
    /// Message: channel id, sequence, log time, publish time, data.
    pub const MESSAGE: u8 = 0x05;
    /// Statistics of the data section.
    pub const STATISTICS: u8 = 0x0B;
    /// Metadata: name, string map.
    pub const METADATA: u8 = 0x0C;
    /// Metadata index: offset, length, name.
    pub const METADATA_INDEX: u8 = 0x0D;
    /// Summary offset: group opcode, start, length.
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    /// Data end: data section CRC.
    pub const DATA_END: u8 = 0x0F;
}

/// The CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320) MCAP uses.
pub(crate) fn crc32(bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut table = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            table[i] = c;
            i += 1;
        }
        table
    };
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c = TABLE[((c ^ b as u32) & 0xFF) as usize] ^ (c >> 8);
    }
    c ^ 0xFFFF_FFFF
}

/// Appends a length-prefixed (`u32`) UTF-8 string.
fn put_str(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

/// Appends a string-to-string map (`u32` byte length, then entries).
fn put_str_map(out: &mut Vec<u8>, map: &BTreeMap<String, String>) {
    let mut body = Vec::new();
    for (k, v) in map {
        put_str(&mut body, k);
        put_str(&mut body, v);
    }
    out.extend_from_slice(&(body.len() as u32).to_le_bytes());
    out.extend_from_slice(&body);
}

/// One record: opcode, `u64` content length, content.
fn record(out: &mut Vec<u8>, opcode: u8, content: &[u8]) {
    out.push(opcode);
    out.extend_from_slice(&(content.len() as u64).to_le_bytes());
    out.extend_from_slice(content);
}

/// A schema as written (kept for the summary section).
struct SchemaEntry {
    id: u16,
    name: String,
    encoding: String,
    data: Vec<u8>,
}

/// A channel as written (kept for the summary section and statistics).
struct ChannelEntry {
    id: u16,
    schema_id: u16,
    topic: String,
    encoding: String,
    messages: u64,
}

/// Builds one MCAP file in memory, records in the order they are added.
pub(crate) struct McapWriter {
    out: Vec<u8>,
    schemas: Vec<SchemaEntry>,
    channels: Vec<ChannelEntry>,
    /// (offset of the record in the file, its length, its name).
    metadata: Vec<(u64, u64, String)>,
    message_count: u64,
    /// (first, last) message log time, ns.
    time_range: Option<(u64, u64)>,
}

impl McapWriter {
    /// A file with `profile` (empty for none) and `library` in its Header.
    pub(crate) fn new(profile: &str, library: &str) -> Self {
        let mut out = MAGIC.to_vec();
        let mut content = Vec::new();
        put_str(&mut content, profile);
        put_str(&mut content, library);
        record(&mut out, op::HEADER, &content);
        McapWriter {
            out,
            schemas: Vec::new(),
            channels: Vec::new(),
            metadata: Vec::new(),
            message_count: 0,
            time_range: None,
        }
    }

    fn schema_content(s: &SchemaEntry) -> Vec<u8> {
        let mut c = Vec::with_capacity(s.data.len() + 64);
        c.extend_from_slice(&s.id.to_le_bytes());
        put_str(&mut c, &s.name);
        put_str(&mut c, &s.encoding);
        c.extend_from_slice(&(s.data.len() as u32).to_le_bytes());
        c.extend_from_slice(&s.data);
        c
    }

    fn channel_content(ch: &ChannelEntry) -> Vec<u8> {
        let mut c = Vec::new();
        c.extend_from_slice(&ch.id.to_le_bytes());
        c.extend_from_slice(&ch.schema_id.to_le_bytes());
        put_str(&mut c, &ch.topic);
        put_str(&mut c, &ch.encoding);
        put_str_map(&mut c, &BTreeMap::new());
        c
    }

    /// Writes a Schema record; returns its id (1, 2, …; 0 means "no schema").
    pub(crate) fn add_schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> u16 {
        let entry = SchemaEntry {
            id: self.schemas.len() as u16 + 1,
            name: name.into(),
            encoding: encoding.into(),
            data: data.to_vec(),
        };
        record(&mut self.out, op::SCHEMA, &Self::schema_content(&entry));
        let id = entry.id;
        self.schemas.push(entry);
        id
    }

    /// Writes a Channel record on `topic`; returns its id (0, 1, …).
    pub(crate) fn add_channel(&mut self, schema_id: u16, topic: &str, encoding: &str) -> u16 {
        let entry = ChannelEntry {
            id: self.channels.len() as u16,
            schema_id,
            topic: topic.into(),
            encoding: encoding.into(),
            messages: 0,
        };
        record(&mut self.out, op::CHANNEL, &Self::channel_content(&entry));
        let id = entry.id;
        self.channels.push(entry);
        id
    }

    /// Writes a Metadata record `name` with `map`.
    pub(crate) fn add_metadata(&mut self, name: &str, map: &BTreeMap<String, String>) {
        let mut c = Vec::new();
        put_str(&mut c, name);
        put_str_map(&mut c, map);
        let offset = self.out.len() as u64;
        record(&mut self.out, op::METADATA, &c);
        let length = self.out.len() as u64 - offset;
        self.metadata.push((offset, length, name.into()));
    }

    /// Writes a Message record on `channel` at `log_time_ns` (also its
    /// publish time) with a per-channel sequence number. A channel id that
    /// was not returned by [`add_channel`](Self::add_channel) writes
    /// nothing (the replay's tests count every channel's messages).
    pub(crate) fn add_message(&mut self, channel: u16, log_time_ns: u64, data: &[u8]) {
        let Some(ch) = self.channels.get_mut(channel as usize) else {
            return;
        };
        let sequence = ch.messages as u32;
        ch.messages += 1;
        self.message_count += 1;
        self.time_range = Some(match self.time_range {
            Some((lo, hi)) => (lo.min(log_time_ns), hi.max(log_time_ns)),
            None => (log_time_ns, log_time_ns),
        });
        self.out.push(op::MESSAGE);
        let len = 2 + 4 + 8 + 8 + data.len() as u64;
        self.out.extend_from_slice(&len.to_le_bytes());
        self.out.extend_from_slice(&channel.to_le_bytes());
        self.out.extend_from_slice(&sequence.to_le_bytes());
        self.out.extend_from_slice(&log_time_ns.to_le_bytes());
        self.out.extend_from_slice(&log_time_ns.to_le_bytes());
        self.out.extend_from_slice(data);
    }

    /// Messages written so far per channel: (topic, count), in channel order.
    pub(crate) fn message_counts(&self) -> Vec<(String, u64)> {
        self.channels
            .iter()
            .map(|c| (c.topic.clone(), c.messages))
            .collect()
    }

    /// The Statistics record's content.
    fn statistics(&self) -> Vec<u8> {
        let (start, end) = self.time_range.unwrap_or((0, 0));
        let mut c = Vec::new();
        c.extend_from_slice(&self.message_count.to_le_bytes());
        c.extend_from_slice(&(self.schemas.len() as u16).to_le_bytes());
        c.extend_from_slice(&(self.channels.len() as u32).to_le_bytes());
        c.extend_from_slice(&0u32.to_le_bytes()); // attachments
        c.extend_from_slice(&(self.metadata.len() as u32).to_le_bytes());
        c.extend_from_slice(&0u32.to_le_bytes()); // chunks
        c.extend_from_slice(&start.to_le_bytes());
        c.extend_from_slice(&end.to_le_bytes());
        let mut counts = Vec::new();
        for ch in &self.channels {
            counts.extend_from_slice(&ch.id.to_le_bytes());
            counts.extend_from_slice(&ch.messages.to_le_bytes());
        }
        c.extend_from_slice(&(counts.len() as u32).to_le_bytes());
        c.extend_from_slice(&counts);
        c
    }

    /// Writes the summary section's groups; returns (opcode, start, length)
    /// of each non-empty group.
    fn write_summary(&mut self) -> Vec<(u8, u64, u64)> {
        let mut groups = Vec::new();
        let schemas: Vec<Vec<u8>> = self.schemas.iter().map(Self::schema_content).collect();
        let channels: Vec<Vec<u8>> = self.channels.iter().map(Self::channel_content).collect();
        let statistics = vec![self.statistics()];
        let metadata: Vec<Vec<u8>> = self
            .metadata
            .iter()
            .map(|(offset, length, name)| {
                let mut c = Vec::new();
                c.extend_from_slice(&offset.to_le_bytes());
                c.extend_from_slice(&length.to_le_bytes());
                put_str(&mut c, name);
                c
            })
            .collect();
        for (opcode, contents) in [
            (op::SCHEMA, schemas),
            (op::CHANNEL, channels),
            (op::STATISTICS, statistics),
            (op::METADATA_INDEX, metadata),
        ] {
            if contents.is_empty() {
                continue;
            }
            let start = self.out.len() as u64;
            for c in &contents {
                record(&mut self.out, opcode, c);
            }
            groups.push((opcode, start, self.out.len() as u64 - start));
        }
        groups
    }

    /// Closes the file: DataEnd, the summary and summary offset sections,
    /// the Footer and the magic. Returns the file's bytes.
    pub(crate) fn finish(mut self) -> Vec<u8> {
        let data_crc = crc32(&self.out);
        record(&mut self.out, op::DATA_END, &data_crc.to_le_bytes());
        let summary_start = self.out.len() as u64;
        let groups = self.write_summary();
        let offsets_start = self.out.len() as u64;
        for (opcode, start, length) in groups {
            let mut c = vec![opcode];
            c.extend_from_slice(&start.to_le_bytes());
            c.extend_from_slice(&length.to_le_bytes());
            record(&mut self.out, op::SUMMARY_OFFSET, &c);
        }
        // Footer: the summary CRC covers the summary section, the summary
        // offset section and the footer up to (not including) the CRC.
        self.out.push(op::FOOTER);
        self.out.extend_from_slice(&20u64.to_le_bytes());
        self.out.extend_from_slice(&summary_start.to_le_bytes());
        self.out.extend_from_slice(&offsets_start.to_le_bytes());
        let summary_crc = crc32(&self.out[summary_start as usize..]);
        self.out.extend_from_slice(&summary_crc.to_le_bytes());
        self.out.extend_from_slice(&MAGIC);
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_of_the_check_string() {
        // The standard check value of CRC-32/ISO-HDLC.
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn an_empty_file_has_both_magics_and_a_footer() {
        let bytes = McapWriter::new("", "test").finish();
        assert_eq!(&bytes[..8], &MAGIC);
        assert_eq!(&bytes[bytes.len() - 8..], &MAGIC);
        // Footer record: opcode, length 20, three fields, then the magic.
        let footer = bytes.len() - 8 - 29;
        assert_eq!(bytes[footer], op::FOOTER);
    }
}
