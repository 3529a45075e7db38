//! `kestrel dataset` and `kestrel screener ...`: the synthetic data set and the detector's tools.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, Result};
use kestrel_screener::dataset::{self, DatasetSpec};

/// `kestrel dataset`: write a YOLO-format data set of rendered defects.
#[derive(clap::Args, Debug)]
pub struct DatasetArgs {
    /// Output folder (created).
    #[arg(long)]
    out: PathBuf,
    /// Number of images, split 8:2 into train and val.
    #[arg(long, default_value_t = 6800)]
    images: usize,
    /// Seed of the generator.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Image side in pixels.
    #[arg(long, default_value_t = 256)]
    size: u32,
    /// Lowest image quality drawn.
    #[arg(long, default_value_t = 0.3)]
    min_quality: f64,
    /// Threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

pub fn dataset(args: DatasetArgs) -> Result<()> {
    anyhow::ensure!(args.images >= 5, "--images: need at least 5 for an 8:2 split, got {}", args.images);
    anyhow::ensure!(args.size >= 32, "--size: must be at least 32 px, got {}", args.size);
    anyhow::ensure!(
        (0.0..=1.0).contains(&args.min_quality),
        "--min-quality: must lie in [0, 1], got {}",
        args.min_quality
    );
    let spec = DatasetSpec {
        images: args.images,
        size: args.size,
        seed: args.seed,
        min_quality: args.min_quality,
        ..DatasetSpec::default()
    };
    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let bar = indicatif::ProgressBar::new(spec.images as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} images {per_sec} eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let done = AtomicU64::new(0);
    dataset::write(&spec, &args.out, threads, &|| {
        done.fetch_add(1, Ordering::Relaxed);
        bar.inc(1);
    })
    .with_context(|| format!("writing the data set to {}", args.out.display()))?;
    bar.finish_and_clear();
    eprintln!("wrote {} images to {}", done.load(Ordering::Relaxed), args.out.display());
    Ok(())
}
