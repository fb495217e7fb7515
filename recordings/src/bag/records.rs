//! The MCAP records a topic reader needs (schemas, channels, messages), in
//! file order, with chunks decompressed and their CRCs checked first.
//!
//! The `mcap` crate's linear reader splits the file into records and
//! decompresses chunks; the three record bodies are parsed here rather than
//! by `mcap::parse_record`, whose string fields allocate the length they
//! read before checking it against the record (a corrupt length asked for
//! gigabytes in the mutation test). For the same reason every chunk
//! header's compression string is checked before the linear reader parses
//! it.

use std::collections::HashMap;

use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::error::BagError;

/// Largest record or decompressed chunk accepted: 64 times the file's
/// size, at least 64 MiB (rosbag2 writes chunks of about 1 MiB).
fn record_limit(file_len: usize) -> usize {
    file_len.saturating_mul(64).max(64 << 20)
}

/// A channel with its schema resolved.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Channel {
    /// The topic.
    pub topic: String,
    /// The schema name, empty without a schema.
    pub schema: String,
    /// The message encoding.
    pub encoding: String,
}

/// Calls `on_message` with every message's channel, log time and payload,
/// in file order.
pub fn messages(
    bytes: &[u8],
    mut on_message: impl FnMut(&Channel, u64, &[u8]) -> Result<(), BagError>,
) -> Result<(), BagError> {
    check_chunk_headers(bytes)?;
    let options = LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(record_limit(bytes.len()));
    let mut reader = LinearReader::new_with_options(options);
    let mut schemas: HashMap<u16, String> = HashMap::new();
    let mut channels: HashMap<u16, Channel> = HashMap::new();
    let mut fed = 0;
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(n) => {
                let n = n.min(bytes.len() - fed);
                reader.insert(n)[..n].copy_from_slice(&bytes[fed..fed + n]);
                reader.notify_read(n);
                fed += n;
            }
            LinearReadEvent::Record { opcode, data } => {
                let mut body = Body { data, pos: 0 };
                match opcode {
                    SCHEMA => {
                        let id = body.u16()?;
                        let name = body.string()?;
                        schemas.insert(id, name);
                    }
                    CHANNEL => {
                        let id = body.u16()?;
                        let schema_id = body.u16()?;
                        let topic = body.string()?;
                        let encoding = body.string()?;
                        let schema = match schema_id {
                            0 => String::new(),
                            s => schemas.get(&s).cloned().ok_or(BagError::Record {
                                what: "a channel refers to a schema not defined before it",
                            })?,
                        };
                        channels.insert(
                            id,
                            Channel {
                                topic,
                                schema,
                                encoding,
                            },
                        );
                    }
                    MESSAGE => {
                        let channel_id = body.u16()?;
                        let _sequence = body.take(4)?;
                        let log_time = body.u64()?;
                        let _publish_time = body.take(8)?;
                        let channel = channels.get(&channel_id).ok_or(BagError::Record {
                            what: "a message is on a channel not defined before it",
                        })?;
                        on_message(channel, log_time, &data[body.pos..])?;
                    }
                    _ => {}
                }
            }
        }
    }
    Ok(())
}

const SCHEMA: u8 = 0x03;
const CHANNEL: u8 = 0x04;
const MESSAGE: u8 = 0x05;
const CHUNK: u8 = 0x06;
const FOOTER: u8 = 0x02;
const MAGIC_LEN: usize = 8;

/// A record body read front to back, every read bounds-checked.
struct Body<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Body<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], BagError> {
        let bytes =
            self.data
                .get(self.pos..self.pos.saturating_add(n))
                .ok_or(BagError::Record {
                    what: "a field runs past the end of its record",
                })?;
        self.pos += n;
        Ok(bytes)
    }

    fn u16(&mut self) -> Result<u16, BagError> {
        let b = self.take(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }

    fn u32(&mut self) -> Result<u32, BagError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn u64(&mut self) -> Result<u64, BagError> {
        let mut a = [0; 8];
        a.copy_from_slice(self.take(8)?);
        Ok(u64::from_le_bytes(a))
    }

    fn string(&mut self) -> Result<String, BagError> {
        let len = self.u32()? as usize;
        let bytes = self.take(len)?;
        String::from_utf8(bytes.to_vec()).map_err(|_| BagError::Record {
            what: "a string is not UTF-8",
        })
    }
}

/// Checks the compression string of every top-level chunk header against
/// its record, so that the linear reader never sizes an allocation by a
/// corrupt one. Stops quietly where the record structure ends; the linear
/// reader reports what is wrong there.
fn check_chunk_headers(bytes: &[u8]) -> Result<(), BagError> {
    let mut pos = MAGIC_LEN;
    while let Some(&opcode) = bytes.get(pos) {
        let Some(len) = bytes.get(pos + 1..pos + 9) else {
            return Ok(());
        };
        let mut l = [0; 8];
        l.copy_from_slice(len);
        let Ok(len) = usize::try_from(u64::from_le_bytes(l)) else {
            return Ok(());
        };
        let start = pos + 9;
        let Some(body) = bytes.get(start..start.saturating_add(len)) else {
            return Ok(());
        };
        if opcode == FOOTER {
            return Ok(());
        }
        if opcode == CHUNK {
            // message start, message end, uncompressed size (u64 each),
            // uncompressed CRC (u32), then the compression string.
            let mut header = Body {
                data: body,
                pos: 28,
            };
            let compression_len = header.u32()? as usize;
            header.take(compression_len)?;
        }
        pos = start + len;
    }
    Ok(())
}
