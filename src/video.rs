//! Rollout videos: a [`Recorder`]'s slots tiled into frames, labelled (episode, step, outcome),
//! and written as a GIF, or as an MP4 through ffmpeg where it is installed.

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};

use zerobot_runtime::render::RgbPicture;
use zerobot_runtime::video::{Recorder, SlotKind};

/// How long the first frame, a contact frame and the last frame are shown, seconds.
const START_S: f64 = 0.5;
const CONTACT_S: f64 = 0.3;
const HOLD_END_S: f64 = 1.5;
/// Pixels between tiles.
const GAP: u32 = 4;
const GAP_COLOUR: [u8; 3] = [40, 40, 40];
const TEXT: [u8; 3] = [255, 255, 255];
const TEXT_BACK: [u8; 3] = [20, 20, 20];
const SUCCESS: [u8; 3] = [40, 160, 60];
const FAILURE: [u8; 3] = [190, 40, 40];

/// What the labels say.
pub struct Labels {
    /// Per recorded env: its first line (for example `episode 3`).
    pub tiles: Vec<String>,
    /// Control steps of an episode.
    pub horizon: u32,
    /// One control step, seconds (the frame time of step frames).
    pub step_s: f64,
    /// A line written across the top of every frame (task, variant, world).
    pub title: String,
}

/// One frame of the video and how long it shows, seconds.
pub struct Frame {
    pub picture: RgbPicture,
    pub seconds: f64,
}

/// The recorder's slots as labelled frames: tiles in a grid of ⌈√n⌉ columns.
pub fn compose(recorder: &Recorder, labels: &Labels) -> Vec<Frame> {
    let n = recorder.envs.len().max(1);
    let columns = (n as f64).sqrt().ceil() as u32;
    let rows = (n as u32).div_ceil(columns);
    let camera = recorder.camera();
    let (tile_w, tile_h) = (camera.width, camera.height);
    let title_h = 14;
    let width = columns * tile_w + (columns + 1) * GAP;
    let height = title_h + rows * tile_h + (rows + 1) * GAP;
    let mut frames = Vec::with_capacity(recorder.slots.len());
    for (index, slot) in recorder.slots.iter().enumerate() {
        let mut canvas = RgbPicture {
            width,
            height,
            pixels: GAP_COLOUR
                .iter()
                .copied()
                .cycle()
                .take((width * height * 3) as usize)
                .collect(),
        };
        draw_text(&mut canvas, GAP, 3, &labels.title, TEXT, None);
        for (k, tile) in slot.pictures.iter().enumerate() {
            let (c, r) = (k as u32 % columns, k as u32 / columns);
            let x0 = GAP + c * (tile_w + GAP);
            let y0 = title_h + GAP + r * (tile_h + GAP);
            blit(&mut canvas, tile, x0, y0);
            let name = labels.tiles.get(k).map_or("", String::as_str);
            draw_text(&mut canvas, x0 + 3, y0 + 3, name, TEXT, Some(TEXT_BACK));
            let step = match slot.kind {
                SlotKind::Start => "start".to_string(),
                SlotKind::Contact => format!("step {}/{} contact", slot.step, labels.horizon),
                SlotKind::Step => format!("step {}/{}", slot.step, labels.horizon),
            };
            draw_text(&mut canvas, x0 + 3, y0 + 13, &step, TEXT, Some(TEXT_BACK));
            if let Some(Some(success)) = slot.outcomes.get(k) {
                let (text, colour) = if *success {
                    ("SUCCESS", SUCCESS)
                } else {
                    ("FAILED", FAILURE)
                };
                draw_text(
                    &mut canvas,
                    x0 + 3,
                    y0 + tile_h - 12,
                    text,
                    TEXT,
                    Some(colour),
                );
            }
        }
        let last =
            index + 1 == recorder.slots.len() || recorder.slots[index + 1].kind == SlotKind::Start;
        let seconds = match slot.kind {
            _ if last => HOLD_END_S,
            SlotKind::Start => START_S,
            SlotKind::Contact => CONTACT_S,
            SlotKind::Step => labels.step_s,
        };
        frames.push(Frame {
            picture: canvas,
            seconds,
        });
    }
    frames
}

fn blit(canvas: &mut RgbPicture, tile: &RgbPicture, x0: u32, y0: u32) {
    for v in 0..tile.height.min(canvas.height.saturating_sub(y0)) {
        let row = (v * tile.width * 3) as usize;
        let take = (tile.width.min(canvas.width.saturating_sub(x0)) * 3) as usize;
        let at = (((y0 + v) * canvas.width + x0) * 3) as usize;
        canvas.pixels[at..at + take].copy_from_slice(&tile.pixels[row..row + take]);
    }
}

/// `text` in the 8×8 font with its top-left corner at (`x`, `y`), on a filled box when `back`
/// is given. Characters outside ASCII show as `?`; what runs off the picture is cut.
pub fn draw_text(
    canvas: &mut RgbPicture,
    x: u32,
    y: u32,
    text: &str,
    colour: [u8; 3],
    back: Option<[u8; 3]>,
) {
    let glyphs: Vec<[u8; 8]> = text
        .chars()
        .map(|ch| {
            let code = if ch.is_ascii() {
                ch as usize
            } else {
                b'?' as usize
            };
            font8x8::legacy::BASIC_LEGACY[code]
        })
        .collect();
    let mut put = |px: u32, py: u32, rgb: [u8; 3]| {
        if px < canvas.width && py < canvas.height {
            let at = ((py * canvas.width + px) * 3) as usize;
            canvas.pixels[at..at + 3].copy_from_slice(&rgb);
        }
    };
    if let Some(back) = back {
        for py in y.saturating_sub(1)..y + 9 {
            for px in x.saturating_sub(2)..x + 8 * glyphs.len() as u32 + 2 {
                put(px, py, back);
            }
        }
    }
    for (i, glyph) in glyphs.iter().enumerate() {
        for (row, bits) in glyph.iter().enumerate() {
            for column in 0..8 {
                if bits & (1 << column) != 0 {
                    put(x + i as u32 * 8 + column, y + row as u32, colour);
                }
            }
        }
    }
}

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default()
}

/// Whether a video can be written to `path`: a `.gif`, or an `.mp4` with ffmpeg installed (checked
/// before a rollout is run for it).
pub fn check_video_path(path: &Path) -> Result<(), String> {
    match extension(path).as_str() {
        "gif" => Ok(()),
        "mp4" if ffmpeg_available() => Ok(()),
        "mp4" => Err(
            "an MP4 needs ffmpeg, and it is not installed here (Debian: `apt-get install ffmpeg`); \
             write a .gif instead"
                .into(),
        ),
        other => Err(format!(
            "{}: cannot write a `.{other}` video; give a path ending in .gif or .mp4",
            path.display()
        )),
    }
}

/// Writes `frames` to `path` by its extension: `.gif`, or `.mp4` through ffmpeg. The file
/// appears whole or not at all.
pub fn write_video(path: &Path, frames: &[Frame]) -> Result<(), String> {
    check_video_path(path)?;
    let extension = extension(path);
    if frames.is_empty() {
        return Err("the rollout produced no frames".into());
    }
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    match extension.as_str() {
        "gif" => {
            let bytes = gif_bytes(frames)?;
            zerobot_plan::files::write_atomic(path, &bytes)
                .map_err(|e| format!("cannot write {}: {e}", path.display()))
        }
        // ffmpeg writes the file itself: into the temporary path, renamed when it is whole.
        _ => {
            let temporary = zerobot_plan::files::temporary_path(path);
            let written = write_mp4(&temporary, frames).and_then(|()| {
                std::fs::rename(&temporary, path)
                    .map_err(|e| format!("cannot move the video to {}: {e}", path.display()))
            });
            if written.is_err() {
                let _ = std::fs::remove_file(&temporary);
            }
            written
        }
    }
}

/// A GIF with one palette for the whole video (learned from a few frames) and each frame after
/// the first stored as its change from the one before (unchanged pixels transparent): the camera
/// is still, so most of a frame is the frame before, and LZW packs the transparent runs.
fn gif_bytes(frames: &[Frame]) -> Result<Vec<u8>, String> {
    const TRANSPARENT: u8 = 255;
    let (width, height) = (frames[0].picture.width, frames[0].picture.height);
    let (w, h) = (
        u16::try_from(width)
            .map_err(|_| format!("a GIF is at most 65535 pixels wide, not {width}"))?,
        u16::try_from(height)
            .map_err(|_| format!("a GIF is at most 65535 pixels high, not {height}"))?,
    );
    let mut sample = Vec::new();
    for k in [0, frames.len() / 2, frames.len() - 1] {
        for rgb in frames[k].picture.pixels.chunks_exact(3) {
            sample.extend_from_slice(&[rgb[0], rgb[1], rgb[2], 255]);
        }
    }
    let quantizer = color_quant::NeuQuant::new(10, usize::from(TRANSPARENT), &sample);
    let mut palette = quantizer.color_map_rgb();
    palette.resize(256 * 3, 0);
    let mut bytes = Vec::new();
    let mut encoder =
        gif::Encoder::new(&mut bytes, w, h, &palette).map_err(|e| format!("GIF: {e}"))?;
    encoder
        .set_repeat(gif::Repeat::Infinite)
        .map_err(|e| format!("GIF: {e}"))?;
    // GIF delays are whole centiseconds: carry the rounding so the video keeps real time.
    let mut owed = 0.0f64;
    let mut previous: Option<Vec<u8>> = None;
    for frame in frames {
        owed += frame.seconds * 100.0;
        let delay = owed.round().clamp(2.0, 65535.0);
        owed -= delay;
        let indices: Vec<u8> = frame
            .picture
            .pixels
            .chunks_exact(3)
            .map(|rgb| quantizer.index_of(&[rgb[0], rgb[1], rgb[2], 255]) as u8)
            .collect();
        let (buffer, transparent) = match &previous {
            Some(before) if before.len() == indices.len() => (
                indices
                    .iter()
                    .zip(before)
                    .map(|(&now, &then)| if now == then { TRANSPARENT } else { now })
                    .collect(),
                Some(TRANSPARENT),
            ),
            _ => (indices.clone(), None),
        };
        let mut gif_frame = gif::Frame::from_indexed_pixels(w, h, buffer, transparent);
        gif_frame.delay = delay as u16;
        gif_frame.dispose = gif::DisposalMethod::Keep;
        encoder
            .write_frame(&gif_frame)
            .map_err(|e| format!("GIF: {e}"))?;
        previous = Some(indices);
    }
    drop(encoder);
    Ok(bytes)
}

/// Whether ffmpeg can be run.
pub fn ffmpeg_available() -> bool {
    Command::new("ffmpeg")
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn write_mp4(path: &Path, frames: &[Frame]) -> Result<(), String> {
    const FPS: f64 = 50.0;
    let (width, height) = (frames[0].picture.width, frames[0].picture.height);
    let mut child = Command::new("ffmpeg")
        .args([
            "-y",
            "-loglevel",
            "error",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
        ])
        .args([
            "-s",
            &format!("{width}x{height}"),
            "-framerate",
            "50",
            "-i",
            "-",
        ])
        .args([
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-pix_fmt",
            "yuv420p",
        ])
        .args(["-f", "mp4"])
        .arg(path)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start ffmpeg: {e}"))?;
    let mut owed = 0.0f64;
    if let Some(stdin) = child.stdin.as_mut() {
        for frame in frames {
            owed += frame.seconds * FPS;
            let repeats = owed.round().max(1.0);
            owed -= repeats;
            for _ in 0..repeats as usize {
                stdin
                    .write_all(&frame.picture.pixels)
                    .map_err(|e| format!("ffmpeg stopped reading: {e}"))?;
            }
        }
    }
    let output = child
        .wait_with_output()
        .map_err(|e| format!("ffmpeg: {e}"))?;
    if !output.status.success() {
        return Err(format!(
            "ffmpeg failed: {}",
            String::from_utf8_lossy(&output.stderr).trim()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_sets_pixels_of_its_glyphs_only() {
        let mut canvas = RgbPicture {
            width: 40,
            height: 12,
            pixels: vec![0; 40 * 12 * 3],
        };
        draw_text(&mut canvas, 0, 0, "I", [255, 255, 255], None);
        let lit = canvas.pixels.chunks(3).filter(|p| p[0] == 255).count();
        let expected: u32 = font8x8::legacy::BASIC_LEGACY[b'I' as usize]
            .iter()
            .map(|r| r.count_ones())
            .sum();
        assert_eq!(lit as u32, expected);
        assert!(expected > 0);
        // Nothing right of the glyph's 8 columns.
        for v in 0..12 {
            for u in 8..40 {
                assert_eq!(canvas.pixels[(v * 40 + u) * 3], 0);
            }
        }
    }
}
