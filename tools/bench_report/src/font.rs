//! Finding a TrueType font at run time and registering it with plotters'
//! `ab_glyph` text backend (no font is bundled, no system library is used).

use std::fs;
use std::path::{Path, PathBuf};

use plotters::style::{register_font, FontStyle};

/// The font tried first (Debian/Ubuntu package `fonts-dejavu-core`).
pub const DEFAULT_FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
/// Where other `.ttf` files are looked for.
const FONT_DIR: &str = "/usr/share/fonts";

/// Picks a font file: `explicit` if given, else [`DEFAULT_FONT`], else the
/// most "regular sans" looking `.ttf` under `/usr/share/fonts`.
pub fn find(explicit: Option<&Path>) -> Result<PathBuf, String> {
    if let Some(path) = explicit {
        return if path.is_file() {
            Ok(path.to_owned())
        } else {
            Err(format!("--font {}: no such file", path.display()))
        };
    }
    if Path::new(DEFAULT_FONT).is_file() {
        return Ok(PathBuf::from(DEFAULT_FONT));
    }
    let mut found = Vec::new();
    collect_ttf(Path::new(FONT_DIR), &mut found);
    found.sort_by_key(|p| (score(p), p.clone()));
    found.into_iter().next().ok_or_else(|| {
        format!(
            "no TrueType font found ({DEFAULT_FONT} is missing and there is no .ttf under \
             {FONT_DIR}); install one with `apt-get install fonts-dejavu-core`, or pass \
             --font PATH/TO/FONT.ttf"
        )
    })
}

/// Lower is better: plain sans fonts before bold, italic, mono or symbol ones.
fn score(path: &Path) -> u32 {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    let mut score = 0;
    if !name.contains("sans") {
        score += 1;
    }
    for bad in [
        "bold",
        "italic",
        "oblique",
        "mono",
        "condensed",
        "light",
        "math",
        "symbol",
    ] {
        if name.contains(bad) {
            score += 2;
        }
    }
    score
}

fn collect_ttf(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for entry in entries.filter_map(Result::ok) {
        let path = entry.path();
        match entry.file_type() {
            Ok(t) if t.is_dir() => collect_ttf(&path, out),
            Ok(_)
                if path
                    .extension()
                    .is_some_and(|e| e.eq_ignore_ascii_case("ttf")) =>
            {
                out.push(path)
            }
            _ => {}
        }
    }
}

/// Reads `path` and registers it as plotters' `sans-serif` font.
pub fn register(path: &Path) -> Result<(), String> {
    let bytes = fs::read(path).map_err(|e| format!("cannot read font {}: {e}", path.display()))?;
    // plotters keeps the bytes for the whole run: leaking them once is fine.
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    register_font("sans-serif", FontStyle::Normal, bytes)
        .map_err(|_| format!("{} is not a usable TrueType font", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefers_regular_sans() {
        let regular = Path::new("/x/DejaVuSans.ttf");
        assert!(score(regular) < score(Path::new("/x/DejaVuSans-Bold.ttf")));
        assert!(score(regular) < score(Path::new("/x/DejaVuSerif.ttf")));
        assert!(score(regular) < score(Path::new("/x/DejaVuMathTeXGyre.ttf")));
    }
}
