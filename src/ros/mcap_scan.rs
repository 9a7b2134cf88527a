//! Reading what a recording holds, however it ends: a scan of an MCAP file's records in order
//! (the MCAP format's records: an opcode byte, a little-endian `u64` length, the body), into
//! chunks (uncompressed, as the node writes them), that keeps every complete record before the
//! first one that is cut short or is not a record, and says where and how the file ends.
//!
//! A file cut anywhere (a killed node's last chunk, a full disk, a copy cut short) ends
//! [`End::Cut`] at the first record that runs past the end; bytes that are not records (an
//! unknown opcode, a length that does not fit its record, bytes after the closing magic) end
//! it [`End::Damaged`] at their offset. The scan reads each byte once: its time is linear in
//! the file's size, and nothing in a file can make it loop.
//!
//! ## References
//! - The MCAP format specification, <https://mcap.dev/spec> (records, chunks, the footer).

use std::collections::BTreeMap;

/// The 8 bytes that open and close an MCAP file.
pub const MAGIC: [u8; 8] = [0x89, b'M', b'C', b'A', b'P', b'0', b'\r', b'\n'];

const HEADER: u8 = 0x01;
const FOOTER: u8 = 0x02;
const SCHEMA: u8 = 0x03;
const CHANNEL: u8 = 0x04;
const MESSAGE: u8 = 0x05;
const CHUNK: u8 = 0x06;
const METADATA: u8 = 0x0C;
const DATA_END: u8 = 0x0F;
/// The highest opcode of the specification (summary offset is 0x0E, data end 0x0F).
const LAST_OPCODE: u8 = 0x0F;

/// How a scanned file ends.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum End {
    /// With its summary, footer and closing magic, as a finished recording does.
    Complete,
    /// With a footer and closing magic but no summary: as a recording ends between two of
    /// its flushes when the node stopped without finishing it (killed, crashed), all that was
    /// flushed in it.
    Unfinished,
    /// Cut short: the record at `offset` runs past the end of the file (`size` bytes).
    Cut {
        /// Where the incomplete record begins.
        offset: u64,
        /// The file's size.
        size: u64,
    },
    /// Bytes that are not records from `offset` on.
    Damaged {
        /// Where.
        offset: u64,
        /// What is wrong there.
        why: String,
    },
}

impl std::fmt::Display for End {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            End::Complete => write!(f, "complete"),
            End::Unfinished => write!(f, "not finished (no summary: the writer stopped between two flushes)"),
            End::Cut { offset, size } => write!(
                f,
                "cut short: the record at byte {offset} runs past the end of the file ({size} bytes)"
            ),
            End::Damaged { offset, why } => write!(f, "damaged at byte {offset}: {why}"),
        }
    }
}

/// A message of the file: where it is, its channel, log time and payload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Message {
    /// The byte offset of its record.
    pub offset: u64,
    /// The channel id.
    pub channel: u16,
    /// Log time (ns).
    pub log_time: u64,
    /// The payload.
    pub data: Vec<u8>,
}

/// What a scan found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Scan {
    /// Channel ids and their topics.
    pub channels: BTreeMap<u16, String>,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// The complete messages, in file order.
    pub messages: Vec<Message>,
    /// How the file ends.
    pub end: End,
}

/// Why a scan could not start.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ScanError {
    /// The file does not begin with the MCAP magic.
    #[error("not an MCAP file: it does not begin with the MCAP magic")]
    NotMcap,
}

/// A bounded reader of one record's body.
struct Body<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Body<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len())?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Some(s)
    }
    fn u16(&mut self) -> Option<u16> {
        self.take(2).map(|b| u16::from_le_bytes([b[0], b[1]]))
    }
    fn u32(&mut self) -> Option<u32> {
        self.take(4).map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")))
    }
    fn u64(&mut self) -> Option<u64> {
        self.take(8).map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }
    fn string(&mut self) -> Option<String> {
        let n = self.u32()? as usize;
        self.take(n).map(|b| String::from_utf8_lossy(b).into_owned())
    }
    fn map(&mut self) -> Option<BTreeMap<String, String>> {
        let n = self.u32()? as usize;
        let mut inner = Body {
            bytes: self.take(n)?,
            at: 0,
        };
        let mut m = BTreeMap::new();
        while inner.at < inner.bytes.len() {
            let k = inner.string()?;
            let v = inner.string()?;
            m.insert(k, v);
        }
        Some(m)
    }
    fn rest(&mut self) -> &'a [u8] {
        let s = &self.bytes[self.at..];
        self.at = self.bytes.len();
        s
    }
}

/// Scans `bytes`, an MCAP file or what is left of one.
pub fn scan(bytes: &[u8]) -> Result<Scan, ScanError> {
    if bytes.len() < MAGIC.len() || bytes[..MAGIC.len()] != MAGIC {
        return Err(ScanError::NotMcap);
    }
    let mut out = Scan {
        channels: BTreeMap::new(),
        metadata: BTreeMap::new(),
        messages: Vec::new(),
        end: End::Cut {
            offset: bytes.len() as u64,
            size: bytes.len() as u64,
        },
    };
    out.end = records(bytes, MAGIC.len(), bytes.len(), &mut out, true);
    Ok(out)
}

/// Scans the records in `bytes[from..to]` (the file's, or a chunk's, whose offsets are the
/// file's); returns how they end.
fn records(bytes: &[u8], from: usize, to: usize, out: &mut Scan, top: bool) -> End {
    let size = bytes.len() as u64;
    let mut at = from;
    // After the data section's end, the summary repeats schemas and channels and indexes the
    // chunks: nothing is taken from it.
    let mut summary = false;
    while at < to {
        let damaged = |why: String| End::Damaged { offset: at as u64, why };
        if to - at < 9 {
            return if top {
                End::Cut {
                    offset: at as u64,
                    size,
                }
            } else {
                damaged("a record's opcode and length do not fit the chunk".into())
            };
        }
        let opcode = bytes[at];
        let length = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().expect("8 bytes"));
        if opcode == 0 || opcode > LAST_OPCODE {
            return damaged(format!("0x{opcode:02x} is not an MCAP record's opcode"));
        }
        let start = at + 9;
        let Some(end) = usize::try_from(length)
            .ok()
            .and_then(|l| start.checked_add(l))
            .filter(|&e| e <= to)
        else {
            return if top {
                End::Cut {
                    offset: at as u64,
                    size,
                }
            } else {
                damaged(format!("a record of {length} bytes runs past its chunk"))
            };
        };
        let mut body = Body {
            bytes: &bytes[start..end],
            at: 0,
        };
        let bad = |what: &str| End::Damaged {
            offset: at as u64,
            why: format!("a {what} record that does not parse"),
        };
        if summary && opcode != FOOTER {
            at = end;
            continue;
        }
        match opcode {
            HEADER if top => {}
            SCHEMA => {}
            CHANNEL => {
                let (Some(id), Some(_schema), Some(topic)) = (body.u16(), body.u16(), body.string()) else {
                    return bad("channel");
                };
                out.channels.insert(id, topic);
            }
            MESSAGE => {
                let (Some(channel), Some(_), Some(log_time), Some(_)) =
                    (body.u16(), body.u32(), body.u64(), body.u64())
                else {
                    return bad("message");
                };
                out.messages.push(Message {
                    offset: at as u64,
                    channel,
                    log_time,
                    data: body.rest().to_vec(),
                });
            }
            CHUNK if top => {
                let (Some(_), Some(_), Some(_), Some(crc), Some(compression), Some(n)) = (
                    body.u64(),
                    body.u64(),
                    body.u64(),
                    body.u32(),
                    body.string(),
                    body.u64(),
                ) else {
                    return bad("chunk");
                };
                if !compression.is_empty() {
                    return damaged(format!(
                        "a chunk compressed with {compression:?}: this node writes none"
                    ));
                }
                let inner = start + body.at;
                let Some(inner_end) = usize::try_from(n)
                    .ok()
                    .and_then(|n| inner.checked_add(n))
                    .filter(|&e| e <= end)
                else {
                    return bad("chunk");
                };
                // A chunk's records carry the CRC-32 of their bytes (0: not computed): a
                // chunk whose bytes changed is damaged, and none of it is taken.
                if crc != 0 && crc32fast::hash(&bytes[inner..inner_end]) != crc {
                    return damaged(format!(
                        "a chunk whose CRC-32 does not match its {} bytes",
                        inner_end - inner
                    ));
                }
                if let e @ (End::Damaged { .. } | End::Cut { .. }) = records(bytes, inner, inner_end, out, false) {
                    return e;
                }
            }
            METADATA if top => {
                let (Some(name), Some(map)) = (body.string(), body.map()) else {
                    return bad("metadata");
                };
                out.metadata.insert(name, map);
            }
            FOOTER if top => {
                let tail = &bytes[end..];
                let summary_start = body.u64().unwrap_or(0);
                return if tail == MAGIC && summary_start == 0 {
                    End::Unfinished
                } else if tail == MAGIC {
                    End::Complete
                } else if tail.len() < MAGIC.len() && MAGIC.starts_with(tail) {
                    End::Cut {
                        offset: end as u64,
                        size,
                    }
                } else if tail.starts_with(&MAGIC) {
                    End::Damaged {
                        offset: (end + MAGIC.len()) as u64,
                        why: format!("{} bytes after the closing magic", tail.len() - MAGIC.len()),
                    }
                } else {
                    End::Damaged {
                        offset: end as u64,
                        why: "the footer is not followed by the closing magic".into(),
                    }
                };
            }
            HEADER | CHUNK | METADATA | FOOTER => {
                return damaged(format!("a record of opcode 0x{opcode:02x} inside a chunk"));
            }
            // The data section's end, indexes, statistics, attachments: nothing a replay needs.
            DATA_END => summary = top,
            _ => {}
        }
        at = end;
    }
    if top {
        End::Cut {
            offset: at as u64,
            size,
        }
    } else {
        End::Complete
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
        let mut r = vec![opcode];
        r.extend_from_slice(&(body.len() as u64).to_le_bytes());
        r.extend_from_slice(body);
        r
    }

    fn string(s: &str) -> Vec<u8> {
        let mut b = (s.len() as u32).to_le_bytes().to_vec();
        b.extend_from_slice(s.as_bytes());
        b
    }

    fn file() -> (Vec<u8>, usize) {
        let mut f = MAGIC.to_vec();
        f.extend(record(HEADER, &[string("ros2"), string("test")].concat()));
        let mut channel = 7u16.to_le_bytes().to_vec();
        channel.extend_from_slice(&1u16.to_le_bytes());
        channel.extend(string("/state"));
        channel.extend(string("cdr"));
        channel.extend_from_slice(&0u32.to_le_bytes());
        let mut message = 7u16.to_le_bytes().to_vec();
        message.extend_from_slice(&1u32.to_le_bytes());
        message.extend_from_slice(&5u64.to_le_bytes());
        message.extend_from_slice(&5u64.to_le_bytes());
        message.extend_from_slice(b"payload");
        let inner = [record(CHANNEL, &channel), record(MESSAGE, &message)].concat();
        let mut chunk = Vec::new();
        for v in [0u64, 5, inner.len() as u64] {
            chunk.extend_from_slice(&v.to_le_bytes());
        }
        chunk.extend_from_slice(&0u32.to_le_bytes());
        chunk.extend(string(""));
        chunk.extend_from_slice(&(inner.len() as u64).to_le_bytes());
        chunk.extend(inner);
        f.extend(record(CHUNK, &chunk));
        let complete_through = f.len();
        f.extend(record(DATA_END, &0u32.to_le_bytes()));
        f.extend(record(FOOTER, &[0u8; 20]));
        f.extend(MAGIC);
        (f, complete_through)
    }

    #[test]
    fn a_whole_file_is_complete_with_its_message() {
        let (f, _) = file();
        let s = scan(&f).unwrap();
        // (Its footer names no summary.)
        assert_eq!(s.end, End::Unfinished);
        assert_eq!(s.channels[&7], "/state");
        assert_eq!(s.messages.len(), 1);
        assert_eq!(
            (s.messages[0].log_time, s.messages[0].data.as_slice()),
            (5, &b"payload"[..])
        );
    }

    #[test]
    fn a_file_cut_anywhere_keeps_every_complete_record_and_says_where_it_ends() {
        let (f, complete_through) = file();
        for cut in 0..f.len() {
            let part = &f[..cut];
            match scan(part) {
                Err(ScanError::NotMcap) => assert!(cut < MAGIC.len(), "cut at {cut}"),
                Ok(s) => {
                    assert!(matches!(s.end, End::Cut { .. }), "cut at {cut}: {:?}", s.end);
                    // The message's chunk is whole from `complete_through` on.
                    assert_eq!(s.messages.len(), usize::from(cut >= complete_through), "cut at {cut}");
                }
            }
        }
    }

    #[test]
    fn flipped_bytes_and_garbage_end_the_scan_at_an_offset_never_in_a_loop() {
        let (f, _) = file();
        for k in MAGIC.len()..f.len() {
            for flip in [0x01u8, 0x80, 0xff] {
                let mut g = f.clone();
                g[k] ^= flip;
                // Whatever it says, it says it: a scan of a damaged file ends.
                let s = scan(&g).unwrap();
                if let End::Damaged { offset, .. } | End::Cut { offset, .. } = s.end {
                    assert!(offset <= g.len() as u64);
                }
            }
        }
        let mut g = f.clone();
        g.extend_from_slice(b"garbage");
        assert_eq!(
            scan(&g).unwrap().end,
            End::Damaged {
                offset: f.len() as u64,
                why: "7 bytes after the closing magic".into()
            }
        );
        assert!(matches!(scan(b"not an mcap file"), Err(ScanError::NotMcap)));
    }
}
