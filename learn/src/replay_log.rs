//! The replay buffer on disk, so a resumed run samples the rows the stopped run held and goes on
//! exactly as an uninterrupted run would. Rows are appended in push order at each checkpoint
//! (the checkpoint then records how many rows it covers), so a crash mid-append loses nothing
//! the checkpoint needs: rows past its count are cut off on resume.
//!
//! File layout: a 32-byte header (magic `KRPLOG01`, the joint observation, action and reward
//! widths as little-endian u32 and 4 bytes of padding, then the push index of the first row as
//! u64), then fixed-size rows of little-endian f32 as [`ReplayBuffer::row_of_push`] lays them out.

use std::fs::{File, OpenOptions};
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::error::{LearnError, Result};
use crate::replay::ReplayBuffer;

/// First bytes of a replay log.
const MAGIC: &[u8; 8] = b"KRPLOG01";
/// Header length in bytes.
const HEADER: u64 = 32;

/// An open replay log, holding pushes `first..first + rows` of one buffer.
#[derive(Debug)]
pub(crate) struct ReplayLog {
    /// The file.
    path: PathBuf,
    /// Push index of its first row.
    first: u64,
    /// Rows it holds.
    rows: u64,
}

fn fail(path: &Path, reason: impl std::fmt::Display) -> LearnError {
    LearnError::Checkpoint { path: path.to_path_buf(), reason: reason.to_string() }
}

fn header(buffer: &ReplayBuffer, first: u64) -> [u8; HEADER as usize] {
    let (ow, aw, n) = buffer.widths();
    let mut h = [0u8; HEADER as usize];
    h[..8].copy_from_slice(MAGIC);
    for (k, w) in [ow, aw, n].into_iter().enumerate() {
        h[8 + 4 * k..12 + 4 * k].copy_from_slice(&(w as u32).to_le_bytes());
    }
    h[24..].copy_from_slice(&first.to_le_bytes());
    h
}

/// Bytes of one row of `buffer`.
fn row_bytes(buffer: &ReplayBuffer) -> u64 {
    4 * buffer.row_floats() as u64
}

impl ReplayLog {
    /// A new log at `path` holding the rows `buffer` holds now, replacing any file there.
    pub(crate) fn create(path: &Path, buffer: &ReplayBuffer) -> Result<ReplayLog> {
        let first = buffer.pushed() - buffer.len() as u64;
        let tmp = path.with_extension("tmp");
        let file = File::create(&tmp).map_err(|e| fail(path, e))?;
        let mut out = BufWriter::new(file);
        out.write_all(&header(buffer, first)).map_err(|e| fail(path, e))?;
        for k in first..buffer.pushed() {
            write_row(&mut out, buffer, k, path)?;
        }
        let file = out.into_inner().map_err(|e| fail(path, e))?;
        file.sync_data().map_err(|e| fail(path, e))?;
        std::fs::rename(&tmp, path).map_err(|e| fail(path, e))?;
        Ok(ReplayLog { path: path.to_path_buf(), first, rows: buffer.pushed() - first })
    }

    /// Open the log at `path` and refill the empty `buffer` with the newest of its first `pushed`
    /// rows (the count the checkpoint recorded); later rows are cut off. Fails, leaving `buffer`
    /// to be rebuilt, when the file is missing, belongs to other shapes or holds too few rows.
    pub(crate) fn resume(path: &Path, buffer: &mut ReplayBuffer, pushed: u64) -> Result<ReplayLog> {
        let file = File::open(path).map_err(|e| fail(path, e))?;
        let size = file.metadata().map_err(|e| fail(path, e))?.len();
        let mut input = BufReader::with_capacity(1 << 20, file);
        let mut h = [0u8; HEADER as usize];
        input.read_exact(&mut h).map_err(|e| fail(path, format!("no header: {e}")))?;
        let first = u64::from_le_bytes(h[24..].try_into().map_err(|_| fail(path, "short header"))?);
        if h != header(buffer, first) {
            return Err(fail(path, "not a replay log of this run's shapes"));
        }
        let row = row_bytes(buffer);
        let rows = (size - HEADER) / row;
        let keep = pushed.min(buffer.capacity() as u64);
        let start = pushed - keep;
        if first > start || first + rows < pushed {
            return Err(fail(
                path,
                format!("holds rows {first}..{}, the checkpoint needs {start}..{pushed}", first + rows),
            ));
        }
        input.seek(SeekFrom::Start(HEADER + (start - first) * row)).map_err(|e| fail(path, e))?;
        buffer.prepare_restore(pushed);
        let mut bytes = vec![0u8; row as usize];
        let mut values = vec![0f32; buffer.row_floats()];
        for k in start..pushed {
            input.read_exact(&mut bytes).map_err(|e| fail(path, e))?;
            for (v, b) in values.iter_mut().zip(bytes.chunks_exact(4)) {
                *v = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            }
            buffer.set_row_of_push(k, &values);
        }
        drop(input);
        let kept = HEADER + (pushed - first) * row;
        if kept < size {
            let file = OpenOptions::new().write(true).open(path).map_err(|e| fail(path, e))?;
            file.set_len(kept).map_err(|e| fail(path, e))?;
        }
        Ok(ReplayLog { path: path.to_path_buf(), first, rows: pushed - first })
    }

    /// Append the rows `buffer` gained since the last sync; they are on disk when this returns.
    /// When the ring overwrote rows before they were saved, or the log has grown to twice the
    /// buffer's capacity, the log is rewritten from the ring instead.
    pub(crate) fn sync(&mut self, buffer: &ReplayBuffer) -> Result<()> {
        let end = self.first + self.rows;
        let lost = buffer.pushed() - end > buffer.len() as u64;
        if lost || self.rows + (buffer.pushed() - end) > 2 * buffer.capacity() as u64 {
            *self = ReplayLog::create(&self.path, buffer)?;
            return Ok(());
        }
        let file = OpenOptions::new().append(true).open(&self.path).map_err(|e| fail(&self.path, e))?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        for k in end..buffer.pushed() {
            write_row(&mut out, buffer, k, &self.path)?;
        }
        let file = out.into_inner().map_err(|e| fail(&self.path, e))?;
        file.sync_data().map_err(|e| fail(&self.path, e))?;
        self.rows = buffer.pushed() - self.first;
        Ok(())
    }

    /// Delete the file: the run is over and nothing will resume from it.
    pub(crate) fn remove(self) -> Result<()> {
        std::fs::remove_file(&self.path).map_err(|e| fail(&self.path, e))
    }
}

fn write_row(out: &mut impl Write, buffer: &ReplayBuffer, k: u64, path: &Path) -> Result<()> {
    let row = buffer.row_of_push(k).ok_or_else(|| fail(path, format!("row {k} is no longer held")))?;
    let bytes: Vec<u8> = row.iter().flat_map(|v| v.to_le_bytes()).collect();
    out.write_all(&bytes).map_err(|e| fail(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn push(buf: &mut ReplayBuffer, k: u64) {
        let x = k as f32;
        buf.push(&[x, x + 0.25], &[-x], &[x * 2.0], &[x + 1.0, x + 1.25], k % 3 == 0, k % 5 == 0);
    }

    /// Two buffers hold the same rows in the same places when they sample the same batches.
    fn same(a: &ReplayBuffer, b: &ReplayBuffer) {
        assert_eq!((a.len(), a.pushed()), (b.len(), b.pushed()));
        let (mut ra, mut rb) = (ChaCha8Rng::seed_from_u64(9), ChaCha8Rng::seed_from_u64(9));
        let (x, y) = (a.sample(32, &mut ra).unwrap(), b.sample(32, &mut rb).unwrap());
        for (p, q) in [(&x.obs, &y.obs), (&x.act, &y.act), (&x.rew, &y.rew), (&x.next_obs, &y.next_obs)] {
            assert_eq!(p.to_vec2::<f32>().unwrap(), q.to_vec2::<f32>().unwrap());
        }
        assert_eq!(x.done.to_vec2::<f32>().unwrap(), y.done.to_vec2::<f32>().unwrap());
        assert_eq!(x.demo.to_vec2::<f32>().unwrap(), y.demo.to_vec2::<f32>().unwrap());
    }

    /// A fresh folder for `name`, its log path, an 8-row buffer and a log of it.
    fn setup(name: &str) -> (PathBuf, PathBuf, ReplayBuffer, ReplayLog) {
        let dir = std::env::temp_dir().join(format!("kestrel-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("replay.log");
        let live = ReplayBuffer::new(8, 1, 2, 1);
        let log = ReplayLog::create(&path, &live).unwrap();
        (dir, path, live, log)
    }

    #[test]
    fn a_resumed_buffer_holds_the_rows_of_the_checkpoint_in_their_places() {
        let (dir, path, mut live, mut log) = setup("replay-log");
        // Checkpoints after 5 and 11 pushes (the ring wrapped), then 2 more rows synced that the
        // checkpoint at 11 does not cover (a crash between the append and the checkpoint).
        for k in 0..5 {
            push(&mut live, k);
        }
        log.sync(&live).unwrap();
        for k in 5..11 {
            push(&mut live, k);
        }
        log.sync(&live).unwrap();
        let at_checkpoint = {
            let mut b = ReplayBuffer::new(8, 1, 2, 1);
            (0..11).for_each(|k| push(&mut b, k));
            b
        };
        push(&mut live, 11);
        push(&mut live, 12);
        log.sync(&live).unwrap();

        let mut back = ReplayBuffer::new(8, 1, 2, 1);
        let mut log = ReplayLog::resume(&path, &mut back, 11).unwrap();
        same(&back, &at_checkpoint);
        // It goes on as the original would: the same pushes give the same buffer, and the log
        // (cut back to 11 rows) takes the new ones.
        let mut original = at_checkpoint;
        for k in 11..30 {
            push(&mut back, k);
            push(&mut original, k);
        }
        same(&back, &original);
        log.sync(&back).unwrap();
        let mut again = ReplayBuffer::new(8, 1, 2, 1);
        ReplayLog::resume(&path, &mut again, 30).unwrap();
        same(&again, &original);
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn a_log_of_other_shapes_or_too_few_rows_is_refused_with_its_path() {
        let (dir, path, mut live, mut log) = setup("replay-refuse");
        (0..4).for_each(|k| push(&mut live, k));
        log.sync(&live).unwrap();
        let short = ReplayLog::resume(&path, &mut ReplayBuffer::new(8, 1, 2, 1), 6).unwrap_err().to_string();
        assert!(short.contains("replay.log") && short.contains("needs 0..6"), "{short}");
        let other = ReplayLog::resume(&path, &mut ReplayBuffer::new(8, 1, 3, 1), 4).unwrap_err().to_string();
        assert!(other.contains("shapes"), "{other}");
        std::fs::write(&path, b"KRP").unwrap();
        let junk = ReplayLog::resume(&path, &mut ReplayBuffer::new(8, 1, 2, 1), 4).unwrap_err().to_string();
        assert!(junk.contains("header"), "{junk}");
        std::fs::remove_dir_all(dir).ok();
    }
}
