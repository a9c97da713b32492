//! `surfcache glyphs --out TRACE`: a glyph-atlas trace, a document viewer
//! (or a code editor) scrolling and zooming through real text in real
//! fonts, each distinct glyph on screen requested once a frame
//! (`surfcache_replay::glyphs` has the layout, the keys and the session).
//!
//! By default the text is the GNU GPL version 3 as Debian ships it
//! (`/usr/share/common-licenses/GPL-3`, package `base-files`) and the fonts
//! are DejaVu Sans, Sans Bold and Sans Mono from `fonts-dejavu-core`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use surfcache_replay::glyphs::{Face, GlyphError, GlyphFonts, GlyphMode, GlyphParams, glyphs};

use crate::options::UsageError;
use crate::output::Output;

/// Debian's fonts (package `fonts-dejavu-core`), where the defaults are.
const FONTS: &str = "/usr/share/fonts/truetype/dejavu";

/// Flags of `surfcache glyphs`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Where to write the trace (`-`: stdout).
    #[arg(long)]
    pub out: PathBuf,
    /// The text to read (UTF-8).
    #[arg(long, default_value = "/usr/share/common-licenses/GPL-3")]
    pub text: PathBuf,
    /// `viewer`: paragraphs reflowed to the window, headings bold, indented
    /// or fenced code monospace; `editor`: every line as it is, monospace.
    #[arg(long, default_value_t = GlyphMode::default())]
    pub mode: GlyphMode,
    /// The body text's font.
    #[arg(
        long,
        default_value = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"
    )]
    pub font: PathBuf,
    /// The headings' font.
    #[arg(
        long,
        default_value = "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf"
    )]
    pub bold_font: PathBuf,
    /// The code's font.
    #[arg(
        long,
        default_value = "/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf"
    )]
    pub mono_font: PathBuf,
    /// Frames of the session (60 a second).
    #[arg(long, default_value_t = GlyphParams::default().frames, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub frames: u32,
    /// Seed of the reader's scrolling and zooming.
    #[arg(long, default_value_t = GlyphParams::default().seed)]
    pub seed: u64,
    /// Window size in pixels, WIDTHxHEIGHT (default: a laptop screen at a
    /// scale of 2).
    #[arg(long, default_value_t = Window::default(), value_parser = parse_window)]
    pub size: Window,
    /// Pixel size of the body text at 100 % (ascent to descent; default:
    /// 16 pixels at a scale of 2).
    #[arg(long, default_value_t = GlyphParams::default().text_px, value_parser = parse_px)]
    pub text_px: f32,
    /// Horizontal subpixel positions a glyph is rasterized at.
    #[arg(long, default_value_t = GlyphParams::default().subpixel_bins, value_parser = clap::value_parser!(u8).range(1..=16))]
    pub subpixel_bins: u8,
    /// Texels of padding on every side of a glyph's box.
    #[arg(long, default_value_t = GlyphParams::default().padding, value_parser = clap::value_parser!(u16).range(0..=16))]
    pub padding: u16,
}

/// A window size in pixels.
#[derive(Clone, Copy, Debug)]
pub struct Window(u32, u32);

impl Default for Window {
    fn default() -> Self {
        let p = GlyphParams::default();
        Window(p.width, p.height)
    }
}

impl std::fmt::Display for Window {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.0, self.1)
    }
}

/// Files larger than this are refused before they are read.
const MAX_FILE: u64 = 64 << 20;

pub fn run(args: Args) -> Result<()> {
    // The output first, as every command opens it before the work.
    let out = Output::open(&args.out)?;
    let shown = Output::describe(&args.out);
    let text = read(&args.text, "text")?;
    let text = String::from_utf8(text)
        .map_err(|e| anyhow::anyhow!("{} is not UTF-8 text: {e}", args.text.display()))?;
    let fonts = [&args.font, &args.bold_font, &args.mono_font]
        .map(|f| read(f, "font"))
        .into_iter()
        .collect::<Result<Vec<_>>>()?;
    let p = GlyphParams {
        seed: args.seed,
        frames: args.frames,
        width: args.size.0,
        height: args.size.1,
        text_px: args.text_px,
        subpixel_bins: args.subpixel_bins,
        padding: args.padding,
        mode: args.mode,
    };
    let fonts_in = GlyphFonts {
        regular: &fonts[0],
        bold: &fonts[1],
        mono: &fonts[2],
    };
    let t = match glyphs(fonts_in, &text, &p) {
        Ok(t) => t,
        Err(GlyphError::Font { face, why }) => {
            let file = match face {
                Face::Regular => &args.font,
                Face::Bold => &args.bold_font,
                Face::Mono => &args.mono_font,
            };
            bail!(
                "{} (the {} font) is not a font: {why}",
                file.display(),
                face.name()
            )
        }
        Err(GlyphError::Empty) => bail!(
            "{} has no character to draw (it is empty or only spaces)",
            args.text.display()
        ),
        Err(e @ GlyphError::Param { .. }) => {
            return Err(UsageError::new("glyphs", e.to_string()).into());
        }
    };
    out.write_trace(&shown, &t.requests)?;
    let s = &t.stats;
    note!(
        "wrote {} requests in {} frames to {shown}: {} distinct glyphs, at most {} a frame, {} zoom steps{}",
        t.requests.len(),
        s.frames,
        s.distinct_keys,
        s.keys_per_frame_max,
        s.zooms,
        if s.too_large > 0 {
            format!(
                "; {} glyphs on screen over 256 texels not requested",
                s.too_large
            )
        } else {
            String::new()
        }
    );
    Ok(())
}

/// Reads a file of at most [`MAX_FILE`] bytes; an error names it, and for
/// the default fonts the package that has them.
fn read(path: &Path, what: &str) -> Result<Vec<u8>> {
    let hint = if path.starts_with(FONTS) {
        " (Debian: apt-get install fonts-dejavu-core)"
    } else {
        ""
    };
    let len = std::fs::metadata(path)
        .with_context(|| format!("reading the {what} {}{hint}", path.display()))?
        .len();
    if len > MAX_FILE {
        bail!(
            "the {what} {} is {len} bytes, over the {MAX_FILE} this command reads",
            path.display()
        );
    }
    std::fs::read(path).with_context(|| format!("reading the {what} {}{hint}", path.display()))
}

fn parse_window(s: &str) -> Result<Window, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}` is not WIDTHxHEIGHT (e.g. 1280x800)"))?;
    let side = |v: &str| match v.trim().parse::<u32>() {
        Ok(n) if (1..=16_384).contains(&n) => Ok(n),
        _ => Err(format!("`{v}` in `{s}` is not a side of 1..=16384 pixels")),
    };
    Ok(Window(side(w)?, side(h)?))
}

fn parse_px(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && (1.0..=256.0).contains(&v) => Ok(v),
        _ => Err(format!("`{s}` is not a pixel size in 1..=256")),
    }
}
