//! Evidence pictures: one element of a screened image re-rendered exactly as the screener
//! rendered it (the same frame, seed and order of draws), with the planted defect's box in green,
//! the detector's boxes in red, and a caption strip beneath, as a PNG.
//!
//! U0 serves them (`GET /missions/{id}/elements/{task}/{element}/image`) and `kestrel mission
//! report` writes them; nothing is stored, so a mission's images cost no space.

use kestrel_core::screening::{ElementInView, ScreeningRng};

use crate::ScreenerError;
use crate::decode::Detection;
use crate::detector::Detector;
use crate::render::{self, Scene, Shot};

/// Side of the rendered view, the detector's input.
pub const SIZE: u32 = 256;
/// Caption lines drawn at most, and the characters of a line that fit the width.
pub const MAX_LINES: usize = 6;
/// Characters of one caption line that fit the picture's width (8-pixel glyphs).
pub const LINE_CHARS: usize = (SIZE / 8) as usize;
/// Pixel rows of one caption line.
const LINE_HEIGHT: u32 = 10;
/// The largest PNG this module writes: the picture and a full caption uncompressed, with the
/// PNG framing (signature, chunks and one filter byte a row) well inside 4 KiB.
pub const MAX_PNG_BYTES: usize = (SIZE * (SIZE + LINE_HEIGHT * MAX_LINES as u32 + 4) * 3) as usize + 4096;

const GREEN: [u8; 3] = [40, 200, 60];
const RED: [u8; 3] = [230, 40, 40];
const INK: [u8; 3] = [235, 238, 243];
const PAPER: [u8; 3] = [29, 36, 48];

/// One view to draw.
pub struct EvidenceRequest<'a> {
    /// The image's elements as they were screened, in order (a fine upload shows one).
    pub frame: &'a [ElementInView],
    /// Which of them to draw.
    pub index: usize,
    /// The seed of the image's screening ([`kestrel_core::env::screening_seed`]).
    pub seed: u64,
    /// Lines of the caption (those past [`MAX_LINES`], and characters past [`LINE_CHARS`], are cut).
    pub caption: Vec<String>,
}

/// A drawn view.
pub struct Evidence {
    /// The PNG file's bytes.
    pub png: Vec<u8>,
    /// The detector's detections on it, in pixels of the [`SIZE`] square (none without a detector).
    pub detections: Vec<Detection>,
    /// The detector's class names, for reading `detections`.
    pub names: Vec<String>,
}

/// A rectangle's outline, `width` pixels wide, clipped to the square image of side `size`.
fn outline(rgb: &mut [u8], size: u32, [x0, y0, x1, y1]: [f32; 4], colour: [u8; 3], width: i64) {
    let s = i64::from(size);
    let (x0, y0, x1, y1) = (x0 as i64, y0 as i64, x1 as i64, y1 as i64);
    let mut put = |x: i64, y: i64| {
        if (0..s).contains(&x) && (0..s).contains(&y) {
            let i = ((y * s + x) * 3) as usize;
            rgb[i..i + 3].copy_from_slice(&colour);
        }
    };
    for w in 0..width {
        for x in x0..=x1 {
            put(x, y0 + w);
            put(x, y1 - w);
        }
        for y in y0..=y1 {
            put(x0 + w, y);
            put(x1 - w, y);
        }
    }
}

/// Writes `text` in the 8×8 public-domain glyphs of `font8x8` at pixel (`x`, `y`) of an image
/// `width` wide; characters without a glyph show as `?`.
fn text(rgb: &mut [u8], width: u32, x: u32, y: u32, line: &str) {
    use font8x8::UnicodeFonts;
    for (k, ch) in line.chars().take(LINE_CHARS).enumerate() {
        let glyph = font8x8::BASIC_FONTS.get(ch).or_else(|| font8x8::BASIC_FONTS.get('?')).unwrap_or([0; 8]);
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8u32 {
                if bits & (1 << col) != 0 {
                    let (px, py) = (x + k as u32 * 8 + col, y + row as u32);
                    if px < width {
                        let i = ((py * width + px) * 3) as usize;
                        if let Some(p) = rgb.get_mut(i..i + 3) {
                            p.copy_from_slice(&INK);
                        }
                    }
                }
            }
        }
    }
}

/// Caption lines folded to [`LINE_CHARS`]: a long line breaks after a comma or a space where it
/// can, the rest indented on the next line.
fn wrap(lines: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    for line in lines {
        let mut rest: &str = line;
        let mut first = true;
        loop {
            let width = if first { LINE_CHARS } else { LINE_CHARS - 2 };
            let indent = if first { "" } else { "  " };
            if rest.chars().count() <= width {
                out.push(format!("{indent}{rest}"));
                break;
            }
            let cut = rest.char_indices().nth(width).map_or(rest.len(), |(i, _)| i);
            let at = rest[..cut].rfind(' ').filter(|&i| i > 0).map_or(cut, |i| i + 1);
            out.push(format!("{indent}{}", rest[..at].trim_end()));
            rest = &rest[at..];
            first = false;
        }
    }
    out
}

/// Encodes 8-bit RGB as PNG in memory.
fn encode(width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>, ScreenerError> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let err = |e: png::EncodingError| ScreenerError::Input(format!("PNG: {e}"));
    enc.write_header().map_err(err)?.write_image_data(rgb).map_err(err)?;
    Ok(out)
}

/// Which of an element's accepted views is its best: the highest quality, the earliest of equals.
pub fn best_view(qualities: impl IntoIterator<Item = f64>) -> Option<usize> {
    qualities.into_iter().enumerate().max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0))).map(|(k, _)| k)
}

/// Draws element `index` of the frame: renders the frame's elements in order from the image's
/// seed up to it (the screener draws them from one generator, so the earlier ones shape it),
/// boxes the planted defects, runs `detector` on it if given and boxes what it finds, and
/// writes the caption (and, with a detector, a line of what it found) beneath.
pub fn draw(request: &EvidenceRequest<'_>, detector: Option<&mut Detector>) -> Result<Evidence, ScreenerError> {
    let Some(target) = request.frame.get(request.index) else {
        return Err(ScreenerError::Input(format!("element {} of a frame of {}", request.index, request.frame.len())));
    };
    let mut rng = ScreeningRng::new(request.seed);
    for e in &request.frame[..request.index] {
        let scene = Scene::for_element(e.task, e.element, e.defect.as_ref());
        render::render(&scene, &Shot { quality: e.quality, view_local: e.view_local }, SIZE, &mut rng);
    }
    let scene = Scene::for_element(target.task, target.element, target.defect.as_ref());
    let mut img =
        render::render(&scene, &Shot { quality: target.quality, view_local: target.view_local }, SIZE, &mut rng);
    let (detections, names) = match detector {
        Some(d) => (d.detect(&img.rgb, SIZE as usize, SIZE as usize)?, d.names().to_vec()),
        None => (Vec::new(), Vec::new()),
    };
    let px = SIZE as f32;
    for l in &img.labels {
        let b = [(l.cx - l.w / 2.0) * px, (l.cy - l.h / 2.0) * px, (l.cx + l.w / 2.0) * px, (l.cy + l.h / 2.0) * px];
        outline(&mut img.rgb, SIZE, b, GREEN, 2);
    }
    for d in &detections {
        outline(&mut img.rgb, SIZE, [d.x0, d.y0, d.x1, d.y1], RED, 1);
    }
    let mut lines = request.caption.clone();
    if !names.is_empty() {
        let found: Vec<String> = detections
            .iter()
            .map(|d| format!("{} {:.2}", names.get(d.class).map_or("?", String::as_str), d.score))
            .collect();
        lines.push(if found.is_empty() {
            "detector: nothing".into()
        } else {
            format!("detector: {}", found.join(", "))
        });
    }
    let mut lines = wrap(&lines);
    lines.truncate(MAX_LINES);
    let strip = if lines.is_empty() { 0 } else { LINE_HEIGHT * lines.len() as u32 + 4 };
    let mut rgb = img.rgb;
    rgb.extend(std::iter::repeat_n(PAPER, (SIZE * strip) as usize).flatten());
    for (k, line) in lines.iter().enumerate() {
        text(&mut rgb, SIZE, 2, SIZE + 3 + k as u32 * LINE_HEIGHT, line);
    }
    Ok(Evidence { png: encode(SIZE, SIZE + strip, &rgb)?, detections, names })
}

#[cfg(test)]
mod tests {
    use super::*;
    use kestrel_core::Vec3;

    #[test]
    fn the_best_view_is_the_sharpest_and_the_first_of_equals() {
        assert_eq!(best_view([0.5, 0.8, 0.8, 0.3]), Some(1));
        assert_eq!(best_view([0.2]), Some(0));
        assert_eq!(best_view([]), None);
    }

    fn element(element: u32, quality: f64) -> ElementInView {
        ElementInView { task: 0, element, quality, view_local: Vec3::new(1.0, 0.0, 0.0), defect: None }
    }

    fn decode(png: &[u8]) -> (u32, u32, Vec<u8>) {
        let mut reader = png::Decoder::new(std::io::Cursor::new(png)).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        (info.width, info.height, buf[..info.buffer_size()].to_vec())
    }

    #[test]
    fn a_later_element_of_a_frame_is_drawn_from_the_draws_the_earlier_ones_left() {
        // The screener renders a frame's elements from one generator, in order: element 1 of a
        // frame is not element 1 alone, and drawing it replays element 0 first.
        let frame = [element(3, 0.9), element(4, 0.9)];
        let caption = Vec::new();
        let second =
            draw(&EvidenceRequest { frame: &frame, index: 1, seed: 7, caption: caption.clone() }, None).unwrap();
        let alone = draw(&EvidenceRequest { frame: &frame[1..], index: 0, seed: 7, caption }, None).unwrap();
        assert_ne!(decode(&second.png).2, decode(&alone.png).2);
        // The same request draws the same picture.
        let again = draw(&EvidenceRequest { frame: &frame, index: 1, seed: 7, caption: Vec::new() }, None).unwrap();
        assert_eq!(second.png, again.png);
    }

    #[test]
    fn a_long_caption_line_folds_at_a_space() {
        let lines = wrap(&["detector: deformation 0.97, corrosion 0.31".to_string(), "short".to_string()]);
        assert_eq!(lines, ["detector: deformation 0.97,", "  corrosion 0.31", "short"]);
        assert!(wrap(&["x".repeat(70)]).iter().all(|l| l.chars().count() <= LINE_CHARS));
    }

    #[test]
    fn the_caption_is_a_strip_beneath_within_the_stated_bound() {
        let frame = [element(0, 0.5)];
        let lines: Vec<String> = (0..9).map(|k| format!("line {k} {}", "x".repeat(60))).collect();
        let e = draw(&EvidenceRequest { frame: &frame, index: 0, seed: 1, caption: lines }, None).unwrap();
        let (w, h, rgb) = decode(&e.png);
        assert_eq!((w, h), (SIZE, SIZE + LINE_HEIGHT * MAX_LINES as u32 + 4), "cut to {MAX_LINES} lines");
        assert!(e.png.len() <= MAX_PNG_BYTES);
        // Ink on the strip: the text is there.
        let strip = &rgb[(SIZE * SIZE * 3) as usize..];
        assert!(strip.chunks(3).any(|p| p == INK) && strip.chunks(3).any(|p| p == PAPER));
        let bare = draw(&EvidenceRequest { frame: &frame, index: 0, seed: 1, caption: Vec::new() }, None).unwrap();
        assert_eq!(decode(&bare.png).1, SIZE, "no caption, no strip");
        assert!(draw(&EvidenceRequest { frame: &frame, index: 1, seed: 1, caption: Vec::new() }, None).is_err());
    }
}
