//! `kestrel dataset` and `kestrel screener ...`: the synthetic data set and the detector's tools.

use std::path::PathBuf;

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
    let bar = crate::output::progress_bar(spec.images as u64, false);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} images {per_sec} eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    dataset::write(&spec, &args.out, threads, &|| bar.inc(1))
        .with_context(|| format!("writing the data set to {}", args.out.display()))?;
    bar.finish_and_clear();
    eprintln!("wrote {} images to {}", spec.images, args.out.display());
    Ok(())
}

/// `kestrel screener ...`.
#[derive(clap::Subcommand, Debug)]
pub enum ScreenerCommand {
    /// mAP@0.5, mAP@0.5:0.95 and per-class precision / recall of a model on a data set.
    Eval(EvalArgs),
    /// Measure the model on rendered elements and write the surrogate's calibration table.
    Calibrate(CalibrateArgs),
}

/// `kestrel screener eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// Data set folder (as `kestrel dataset` writes it).
    #[arg(long)]
    data: PathBuf,
    /// Split to evaluate: val, train or all.
    #[arg(long, default_value = "val")]
    split: String,
    /// ONNX model (default: the shipped FP32 model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Operating threshold for precision and recall (default: ϑ_low of the presets).
    #[arg(long, default_value_t = 0.6)]
    conf: f64,
    /// Write the report as JSON here too.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// `kestrel screener calibrate`.
#[derive(clap::Args, Debug)]
pub struct CalibrateArgs {
    /// Where to write the table.
    #[arg(long, default_value = "core/data/screener_calibration.json")]
    out: PathBuf,
    /// ONNX model (default: the shipped FP32 model).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Quality bins over [0, 1].
    #[arg(long, default_value_t = 10)]
    bins: usize,
    /// Elements measured per (state, bin).
    #[arg(long, default_value_t = 100)]
    per_cell: usize,
    /// Seed of the draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Threads (one ONNX Runtime session each).
    #[arg(long)]
    threads: Option<usize>,
}

fn model_or_shipped(model: Option<PathBuf>) -> PathBuf {
    model.unwrap_or_else(kestrel_screener::onnx_screener::shipped_model)
}

pub fn screener(command: ScreenerCommand) -> Result<()> {
    match command {
        ScreenerCommand::Eval(args) => eval(args),
        ScreenerCommand::Calibrate(args) => calibrate(args),
    }
}

fn eval(args: EvalArgs) -> Result<()> {
    use kestrel_core::defect::DefectClass;
    use kestrel_screener::detector::{Detector, DetectorOptions};
    use kestrel_screener::map::{self, CocoBox};

    let splits: Vec<&str> = match args.split.as_str() {
        "val" => vec!["val"],
        "train" => vec!["train"],
        "all" => vec!["train", "val"],
        other => anyhow::bail!("--split: expected val, train or all, got {other:?}"),
    };
    anyhow::ensure!((0.0..=1.0).contains(&args.conf), "--conf: must lie in [0, 1], got {}", args.conf);
    let model = model_or_shipped(args.model);
    let mut det = Detector::load(&model, DetectorOptions::default())?;
    // The data set's labels are Kestrel's class indices; the model's classes are paired with
    // them by name, and a model without all four is refused before any image is read.
    let class_map = kestrel_screener::onnx_screener::defect_classes(det.names())
        .map_err(|reason| anyhow::anyhow!("--model {}: {reason}", model.display()))?;
    let mut files = Vec::new();
    for split in &splits {
        let dir = args.data.join("images").join(split);
        let entries = std::fs::read_dir(&dir).with_context(|| format!("--data: cannot read {}", dir.display()))?;
        for e in entries {
            let p = e?.path();
            if p.extension().is_some_and(|x| x == "png") {
                files.push((split.to_string(), p));
            }
        }
    }
    files.sort();
    anyhow::ensure!(!files.is_empty(), "--data: no PNG images under {}/images/{}", args.data.display(), args.split);
    let bar = crate::output::progress_bar(files.len() as u64, false);
    let (mut gts, mut dets) = (Vec::new(), Vec::new());
    for (i, (split, path)) in files.iter().enumerate() {
        let (w, h, rgb) = kestrel_screener::dataset::read_png(path).map_err(anyhow::Error::msg)?;
        let label =
            args.data.join("labels").join(split).join(path.with_extension("txt").file_name().unwrap_or_default());
        let text = std::fs::read_to_string(&label).with_context(|| format!("reading {}", label.display()))?;
        for (ln, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let v: Vec<f64> = line
                .split_whitespace()
                .map(str::parse)
                .collect::<Result<_, _>>()
                .with_context(|| format!("{}:{}: expected 'class cx cy w h'", label.display(), ln + 1))?;
            anyhow::ensure!(v.len() == 5, "{}:{}: expected 5 fields, got {}", label.display(), ln + 1, v.len());
            let (fw, fh) = (f64::from(w), f64::from(h));
            gts.push(CocoBox {
                image: i as u32,
                class: v[0] as usize,
                bbox: [(v[1] - v[3] / 2.0) * fw, (v[2] - v[4] / 2.0) * fh, v[3] * fw, v[4] * fh],
                score: 0.0,
            });
        }
        for d in det.detect(&rgb, w as usize, h as usize)? {
            let Some(&Some(class)) = class_map.get(d.class) else { continue };
            dets.push(CocoBox {
                image: i as u32,
                class,
                bbox: [f64::from(d.x0), f64::from(d.y0), f64::from(d.x1 - d.x0), f64::from(d.y1 - d.y0)],
                score: f64::from(d.score),
            });
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let classes = DefectClass::COUNT;
    let r = map::evaluate(&gts, &dets, classes, 100, args.conf);
    let mut out = format!(
        "model {}\nimages {} ({}), boxes {}\nmAP@0.5       {:.4}\nmAP@0.5:0.95  {:.4}\n\n{:<12} {:>6} {:>8} {:>8} {:>10} {:>10}\n",
        model.display(),
        files.len(),
        args.split,
        gts.len(),
        r.map50,
        r.map50_95,
        "class",
        "boxes",
        "AP50",
        "AP",
        format!("P@{:.2}", args.conf),
        format!("R@{:.2}", args.conf)
    );
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.4}"));
    for c in 0..classes {
        let name = DefectClass::ALL[c].name();
        out.push_str(&format!(
            "{:<12} {:>6} {:>8} {:>8} {:>10} {:>10}\n",
            name,
            r.ground_truth[c],
            fmt(r.ap50[c]),
            fmt(r.ap50_95[c]),
            fmt(r.precision[c]),
            fmt(r.recall[c])
        ));
    }
    crate::output::print(&out)?;
    if let Some(path) = args.json {
        std::fs::write(&path, serde_json::to_string_pretty(&r)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn calibrate(args: CalibrateArgs) -> Result<()> {
    anyhow::ensure!(args.bins > 0, "--bins: must be > 0");
    anyhow::ensure!(args.per_cell > 0, "--per-cell: must be > 0");
    let model = model_or_shipped(args.model);
    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let started = std::time::Instant::now();
    let table = kestrel_screener::calibrate::measure(&model, args.bins, args.per_cell, args.seed, threads)?;
    std::fs::write(&args.out, serde_json::to_string(&table)? + "\n")
        .with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!(
        "measured {} elements in {:.0} s; wrote {}",
        table.cells.iter().map(Vec::len).sum::<usize>(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

/// Which screener a command uses: `--screener surrogate|onnx` and `--model`.
#[derive(clap::Args, Debug, Clone)]
pub struct ScreenerChoice {
    /// surrogate (the calibrated table, fast) or onnx (render each element and run the real
    /// detector). Default: onnx for `kestrel demo`, the surrogate for every other command.
    #[arg(long)]
    screener: Option<String>,
    /// The ONNX model for --screener onnx (default: the shipped FP32 model).
    #[arg(long)]
    model: Option<PathBuf>,
}

impl ScreenerChoice {
    /// The ONNX model to load, or `None` for the surrogate, which is the default.
    pub fn model(&self) -> Result<Option<PathBuf>> {
        self.resolve("surrogate")
    }

    /// As [`ScreenerChoice::model`], with the detector as the default (`kestrel demo`): the
    /// system's workers screen with the real model unless told otherwise.
    pub fn model_or_detector(&self) -> Result<Option<PathBuf>> {
        self.resolve("onnx")
    }

    fn resolve(&self, default: &str) -> Result<Option<PathBuf>> {
        match self.screener.as_deref().unwrap_or(default) {
            "surrogate" => {
                anyhow::ensure!(self.model.is_none(), "--model: only used with --screener onnx");
                Ok(None)
            }
            "onnx" => Ok(Some(model_or_shipped(self.model.clone()))),
            other => anyhow::bail!("--screener: expected surrogate or onnx, got {other:?}"),
        }
    }

    /// Builds the screener.
    pub fn build(&self) -> Result<Box<dyn kestrel_core::screening::Screener>> {
        Ok(kestrel_screener::onnx_screener::load_or_surrogate(self.model()?.as_deref())?)
    }
}
