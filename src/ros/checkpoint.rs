//! A recording's file that is a complete MCAP file after every flush: the records written so
//! far, then a data end, a footer without a summary and the closing magic (50 bytes), which
//! the next write overwrites. The MCAP writer holds each chunk in memory until the flush
//! (chunks end only at flushes), so between two flushes the file on disk is the last flush's,
//! whole: a node killed then (SIGKILL, an out-of-memory kill, `docker kill`) leaves a file
//! that the standard readers read to its end, without its summary, losing only what came
//! after that flush. A flush also asks the disk to keep the data (`fsync`), so a power loss
//! loses no more. A node killed during a flush's own write leaves a cut file, which
//! `ribbon-sim replay` reads to the last complete record.
//!
//! A write that fails (a full disk, a file size limit) truncates the file back to the last
//! flush and puts the tail there again, so that what was recorded until then stays readable.

use super::mcap_scan::MAGIC;
use std::fs::File;
use std::io::{self, Seek, SeekFrom, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The tail: a data end (opcode 0x0F, no CRC), a footer (opcode 0x02) with no summary, the
/// magic.
fn tail() -> Vec<u8> {
    let mut t = vec![0x0F];
    t.extend_from_slice(&4u64.to_le_bytes());
    t.extend_from_slice(&0u32.to_le_bytes());
    t.push(0x02);
    t.extend_from_slice(&20u64.to_le_bytes());
    t.extend_from_slice(&[0; 20]);
    t.extend_from_slice(&MAGIC);
    t
}

/// See the module doc. Its position, as the MCAP writer sees it, is that of the records
/// alone: the tail is invisible to it.
#[derive(Debug)]
pub struct CheckpointFile {
    file: File,
    /// The end of the records (where the next write goes).
    pos: u64,
    /// The end of the records at the last flush.
    flushed: u64,
    /// Whether the tail stands at `pos`.
    tailed: bool,
    /// Set before the MCAP writer writes its own footer: its last flush adds no tail.
    closing: Arc<AtomicBool>,
    /// Whether a write has failed: the file is back at the last flush, and stays there.
    failed: bool,
}

impl CheckpointFile {
    /// Wraps a newly created, empty `file`; `closing` is set before the writer finishes.
    pub fn new(file: File, closing: Arc<AtomicBool>) -> Self {
        Self {
            file,
            pos: 0,
            flushed: 0,
            tailed: false,
            closing,
            failed: false,
        }
    }

    /// After a failed write: the file cut back to the last flush, with its tail.
    fn salvage(&mut self) {
        self.failed = true;
        let t = tail();
        let _ = self.file.set_len(self.flushed);
        if self.file.seek(SeekFrom::Start(self.flushed)).is_ok() && self.file.write_all(&t).is_ok() {
            let _ = self.file.sync_data();
        }
    }

    fn failure(&mut self, e: io::Error) -> io::Error {
        if !self.failed {
            self.salvage();
        }
        e
    }
}

impl Write for CheckpointFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if self.failed {
            return Err(io::Error::other("the recording stopped after a failed write"));
        }
        if self.tailed {
            self.file.seek(SeekFrom::Start(self.pos)).map_err(|e| self.failure(e))?;
            self.tailed = false;
        }
        let n = self.file.write(buf).map_err(|e| self.failure(e))?;
        self.pos += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        if self.failed {
            return Err(io::Error::other("the recording stopped after a failed write"));
        }
        if !self.tailed && !self.closing.load(Ordering::SeqCst) {
            self.file.write_all(&tail()).map_err(|e| self.failure(e))?;
            self.tailed = true;
        }
        self.file.sync_data().map_err(|e| self.failure(e))?;
        self.flushed = self.pos;
        Ok(())
    }
}

impl Seek for CheckpointFile {
    /// Only the position is asked for (the writer does not seek when it buffers its chunks).
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        match to {
            SeekFrom::Current(0) => Ok(self.pos),
            _ => Err(io::Error::other("a checkpointed recording is written in order")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::mcap_scan::{End, scan};

    fn writer(path: &std::path::Path) -> (mcap::Writer<CheckpointFile>, Arc<AtomicBool>) {
        let closing = Arc::new(AtomicBool::new(false));
        let file = CheckpointFile::new(File::create(path).unwrap(), closing.clone());
        let w = mcap::WriteOptions::new()
            .compression(None)
            .disable_seeking(true)
            .chunk_size(None)
            .profile("ros2")
            .create(file)
            .unwrap();
        (w, closing)
    }

    #[test]
    fn after_every_flush_the_file_is_complete_and_the_finished_one_too() {
        let dir = std::env::temp_dir().join(format!("ribbon-checkpoint-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("f.mcap");
        let (mut w, closing) = writer(&path);
        let schema = w
            .add_schema("std_msgs/msg/UInt64", "ros2msg", b"uint64 data\n")
            .unwrap();
        let channel = w.add_channel(schema, "/t", "cdr", &Default::default()).unwrap();
        for k in 0..5u64 {
            for j in 0..10u64 {
                let header = mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: (10 * k + j) as u32,
                    log_time: 10 * k + j,
                    publish_time: 10 * k + j,
                };
                w.write_to_known_channel(&header, &j.to_le_bytes()).unwrap();
            }
            w.flush().unwrap();
            // What a kill now would leave: complete, every message so far in it.
            let bytes = std::fs::read(&path).unwrap();
            let s = scan(&bytes).unwrap();
            assert_eq!(s.end, End::Unfinished, "after flush {k}");
            assert_eq!(s.messages.len() as u64, 10 * (k + 1), "after flush {k}");
            // And the mcap crate's own reader agrees.
            let n = mcap::MessageStream::new(&bytes).unwrap().filter_map(Result::ok).count();
            assert_eq!(n as u64, 10 * (k + 1));
        }
        closing.store(true, Ordering::SeqCst);
        w.finish().unwrap();
        drop(w);
        let bytes = std::fs::read(&path).unwrap();
        let s = scan(&bytes).unwrap();
        assert_eq!((s.end, s.messages.len()), (End::Complete, 50));
        // A byte changed in a chunk: its CRC finds it, and the scan keeps what came before.
        let mut damaged = bytes.clone();
        let k = s.messages[25].offset as usize + 12;
        damaged[k] ^= 0x10;
        let s = scan(&damaged).unwrap();
        assert!(
            matches!(s.end, End::Damaged { offset, .. } if offset as usize <= k),
            "{:?}",
            s.end
        );
        assert!(s.messages.len() < 50);
        // A finished file has its summary: the indexed reader finds it.
        let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
        assert_eq!(summary.stats.map(|s| s.message_count), Some(50));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
