//! What the training tests share.

use std::path::Path;

use kestrel_learn::run::{EpisodeRecord, SPS};
use kestrel_learn::trainer::RunDir;

/// A run's records without the wall-clock rate, which no two runs share.
pub(crate) fn records(dir: &Path) -> Vec<EpisodeRecord> {
    let lines = std::fs::read_to_string(RunDir { dir: dir.to_path_buf() }.metrics()).unwrap();
    lines
        .lines()
        .map(|l| {
            let mut r = serde_json::from_str::<EpisodeRecord>(l).unwrap();
            r.metrics.retain(|(name, _)| name != SPS);
            r
        })
        .collect()
}
