//! The YOLO-format data set: rendered patches with their boxes, split 8:2 into train and val,
//! in the layout standard YOLO tools read (`images/{train,val}`, `labels/{train,val}` with one
//! `class cx cy w h` line per box, normalised, and `data.yaml` naming the classes).

use std::io::Write;
use std::path::{Path, PathBuf};

use kestrel_core::defect::DefectClass;
use kestrel_core::mission::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::render::{self, Rendered, Scene, Shot};

/// What a data set holds and how its shots are drawn.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DatasetSpec {
    /// Number of images in all.
    pub images: usize,
    /// Side of each (square) image in pixels.
    pub size: u32,
    /// Seed: image i is drawn from stream i of ChaCha8 at this seed.
    pub seed: u64,
    /// Share of images in the validation split.
    pub val_fraction: f64,
    /// Lowest image quality drawn (qualities are uniform in [min_quality, 1]).
    pub min_quality: f64,
    /// Lowest cosine of the incidence angle drawn (uniform in [min_incidence_cos, 1]).
    pub min_incidence_cos: f64,
}

impl Default for DatasetSpec {
    fn default() -> Self {
        DatasetSpec { images: 6800, size: 256, seed: 0, val_fraction: 0.2, min_quality: 0.3, min_incidence_cos: 0.5 }
    }
}

/// One drawn sample: the shot's parameters and its rendering.
#[derive(Clone, Debug)]
pub struct Sample {
    /// Index in the data set.
    pub index: usize,
    /// The shot's quality.
    pub quality: f64,
    /// The view direction (element tangent frame).
    pub view_local: Vec3,
    /// The image and its boxes.
    pub image: Rendered,
}

/// Draws sample `index` of the data set: 0 to 3 defects of uniform class, a random material,
/// quality and view. Independent of every other index, so any subset can be redrawn.
pub fn sample(spec: &DatasetSpec, index: usize) -> Sample {
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    rng.set_stream(index as u64);
    let count = match rng.random_range(0.0..1.0) {
        x if x < 0.15 => 0,
        x if x < 0.6 => 1,
        x if x < 0.9 => 2,
        _ => 3,
    };
    let defects: Vec<(DefectClass, f64)> = (0..count)
        .map(|_| {
            (DefectClass::ALL[rng.random_range(0..DefectClass::COUNT)], rng.random_range(0.0..std::f64::consts::PI))
        })
        .collect();
    let scene = Scene::random(&mut rng, &defects);
    let quality = rng.random_range(spec.min_quality..=1.0);
    let view_local = random_view(&mut rng, spec.min_incidence_cos);
    let image = render::render(&scene, &Shot { quality, view_local }, spec.size, &mut rng);
    Sample { index, quality, view_local, image }
}

/// A unit view direction whose incidence cosine is uniform in [min_cos, 1], azimuth uniform.
pub fn random_view(rng: &mut impl Rng, min_cos: f64) -> Vec3 {
    let cos = rng.random_range(min_cos..=1.0);
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let az = rng.random_range(0.0..std::f64::consts::TAU);
    Vec3::new(cos, sin * az.cos(), sin * az.sin())
}

/// Is sample `index` in the validation split? The last `val_fraction` of the indices are.
pub fn is_val(spec: &DatasetSpec, index: usize) -> bool {
    index >= spec.images - (spec.images as f64 * spec.val_fraction).round() as usize
}

/// Writing a data set failed.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// PNG encoding failed.
    #[error("{path}: {source}")]
    Png {
        /// The file.
        path: PathBuf,
        /// Why.
        source: png::EncodingError,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |source| DatasetError::Io { path: path.to_path_buf(), source }
}

/// Writes an RGB image as PNG.
pub fn write_png(path: &Path, size: u32, rgb: &[u8]) -> Result<(), DatasetError> {
    let file = std::fs::File::create(path).map_err(io(path))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), size, size);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let png_err = |source| DatasetError::Png { path: path.to_path_buf(), source };
    let mut w = enc.write_header().map_err(png_err)?;
    w.write_image_data(rgb).map_err(png_err)
}

/// Reads a PNG as 8-bit RGB (what [`write_png`] writes; grey and RGBA are converted).
pub fn read_png(path: &Path) -> Result<(u32, u32, Vec<u8>), String> {
    let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec.read_info().map_err(|e| format!("{}: {e}", path.display()))?;
    let mut buf = vec![0; reader.output_buffer_size().ok_or_else(|| format!("{}: image too large", path.display()))?];
    let info = reader.next_frame(&mut buf).map_err(|e| format!("{}: {e}", path.display()))?;
    buf.truncate(info.buffer_size());
    let (w, h) = (info.width, info.height);
    let rgb = match info.color_type {
        png::ColorType::Rgb => buf,
        png::ColorType::Rgba => buf.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect(),
        png::ColorType::Grayscale => buf.iter().flat_map(|&g| [g, g, g]).collect(),
        png::ColorType::GrayscaleAlpha => buf.chunks_exact(2).flat_map(|p| [p[0], p[0], p[0]]).collect(),
        png::ColorType::Indexed => return Err(format!("{}: indexed PNG not expanded", path.display())),
    };
    Ok((w, h, rgb))
}

/// Writes the data set under `out`, on `threads` threads, calling `progress` after each image.
/// Also writes `samples.jsonl` with each image's quality and view, for calibration.
pub fn write(spec: &DatasetSpec, out: &Path, threads: usize, progress: &(dyn Fn() + Sync)) -> Result<(), DatasetError> {
    for split in ["train", "val"] {
        for kind in ["images", "labels"] {
            let dir = out.join(kind).join(split);
            std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        }
    }
    let yaml = out.join("data.yaml");
    let names: Vec<&str> = DefectClass::ALL.iter().map(|c| c.name()).collect();
    // Ultralytics resolves a relative `path` against the working directory (and, in older
    // releases, under its datasets folder), so `path: .` worked only from inside this folder:
    // the absolute path reads the same from anywhere.
    let root = std::fs::canonicalize(out).map_err(io(out))?;
    let text = format!(
        "# Kestrel synthetic defects: {} images of {}x{} px, seed {}, split {:.0}:{:.0}.\npath: {}\ntrain: images/train\nval: images/val\nnc: {}\nnames: [{}]\n",
        spec.images,
        spec.size,
        spec.size,
        spec.seed,
        (1.0 - spec.val_fraction) * 10.0,
        spec.val_fraction * 10.0,
        yaml_string(&root.to_string_lossy()),
        names.len(),
        names.join(", ")
    );
    std::fs::write(&yaml, text).map_err(io(&yaml))?;
    let spec_path = out.join("dataset.json");
    std::fs::write(&spec_path, serde_json::to_string_pretty(spec).unwrap_or_default()).map_err(io(&spec_path))?;

    let threads = threads.max(1);
    let results: Vec<Result<Vec<String>, DatasetError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                scope.spawn(move || {
                    let mut meta = Vec::new();
                    for index in (t..spec.images).step_by(threads) {
                        let s = sample(spec, index);
                        let split = if is_val(spec, index) { "val" } else { "train" };
                        let stem = format!("{index:06}");
                        let img = out.join("images").join(split).join(format!("{stem}.png"));
                        write_png(&img, s.image.size, &s.image.rgb)?;
                        let lbl = out.join("labels").join(split).join(format!("{stem}.txt"));
                        let mut text = String::new();
                        for l in &s.image.labels {
                            text.push_str(&format!(
                                "{} {:.6} {:.6} {:.6} {:.6}\n",
                                l.class.index(),
                                l.cx,
                                l.cy,
                                l.w,
                                l.h
                            ));
                        }
                        std::fs::write(&lbl, text).map_err(io(&lbl))?;
                        meta.push(format!(
                            "{{\"index\":{index},\"split\":\"{split}\",\"quality\":{},\"incidence_cos\":{}}}",
                            s.quality, s.view_local.x
                        ));
                        progress();
                    }
                    Ok(meta)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|_| Ok(Vec::new()))).collect()
    });
    let mut lines = Vec::new();
    for r in results {
        lines.extend(r?);
    }
    lines.sort();
    let meta_path = out.join("samples.jsonl");
    let mut f = std::fs::File::create(&meta_path).map_err(io(&meta_path))?;
    for l in lines {
        writeln!(f, "{l}").map_err(io(&meta_path))?;
    }
    Ok(())
}

/// `s` as a YAML double-quoted scalar (a path may hold `: `, `#` or quotes).
fn yaml_string(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}
