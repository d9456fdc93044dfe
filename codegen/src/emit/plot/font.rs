//! The plots' font: a TrueType file found on disk at run time, registered
//! once per process as "sans-serif" (no fontconfig or freetype).

use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::{register_font, FontFamily};

/// Environment variable that, when set, names the TrueType font to use first.
pub const FONT_ENV: &str = "DSWMPC_PLOT_FONT";
/// Font files tried in order (after [`FONT_ENV`]).
pub const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", // Debian/Ubuntu: fonts-dejavu-core
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",          // Fedora (older), Alpine
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf", // Fedora
    "/usr/share/fonts/TTF/DejaVuSans.ttf",             // Arch
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

const SANS: FontFamily<'static> = FontFamily::SansSerif;

/// Find a TrueType font and register it (once per process) as "sans-serif"
/// (also used by the simulator's plots).
pub fn ensure_font() -> Result<(), String> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(load_font).clone()
}

fn load_font() -> Result<(), String> {
    let mut tried: Vec<String> = Vec::new();
    if let Some(p) = std::env::var_os(FONT_ENV).filter(|p| !p.is_empty()) {
        tried.push(p.to_string_lossy().into_owned());
    }
    tried.extend(FONT_CANDIDATES.iter().map(|s| s.to_string()));
    load_font_from(&tried)
}

/// Font files read for the plots, kept for the life of the process in
/// statics: plotters keeps `&'static` font data. One slot per file read (the
/// candidates tried, then a bold face); the fonts are loaded once per process.
const FONT_SLOTS: usize = 16;
static FONT_DATA: [OnceLock<Vec<u8>>; FONT_SLOTS] = [const { OnceLock::new() }; FONT_SLOTS];

/// The bytes of `path` in the next free slot of [`FONT_DATA`]; None if it
/// cannot be read or every slot is taken.
fn keep_font_file(path: &str) -> Option<&'static [u8]> {
    let bytes = std::fs::read(path).ok()?;
    let slot = FONT_DATA.iter().find(|s| s.get().is_none())?;
    Some(slot.get_or_init(|| bytes).as_slice())
}

/// Register the first readable, parseable font of `tried`.
pub(super) fn load_font_from(tried: &[String]) -> Result<(), String> {
    for candidate in tried {
        let Some(bytes) = keep_font_file(candidate) else {
            continue;
        };
        if register_font(SANS.as_str(), FontStyle::Normal, bytes).is_err() {
            continue;
        }
        // Bold for titles if a sibling "-Bold" file exists; otherwise the
        // regular face is used for bold too (plotters falls back to Normal).
        if let Some(b) = bold_sibling(candidate).and_then(|p| keep_font_file(&p)) {
            let _ = register_font(SANS.as_str(), FontStyle::Bold, b);
        }
        return Ok(());
    }
    Err(format!(
        "no usable TrueType font for plots; tried: {} \
         (install the Debian package fonts-dejavu-core, or set {FONT_ENV} to a .ttf file)",
        tried.join(", ")
    ))
}

fn bold_sibling(path: &str) -> Option<String> {
    if let Some(stem) = path.strip_suffix("-Regular.ttf") {
        Some(format!("{stem}-Bold.ttf"))
    } else {
        path.strip_suffix(".ttf")
            .map(|stem| format!("{stem}-Bold.ttf"))
    }
}

/// Bold sans-serif text (after [`ensure_font`]).
pub fn title_font(size: u32) -> TextStyle<'static> {
    (SANS, size, FontStyle::Bold).into_font().color(&BLACK)
}

/// Regular sans-serif text (after [`ensure_font`]).
pub fn text_font(size: u32) -> TextStyle<'static> {
    (SANS, size).into_font().color(&BLACK)
}
