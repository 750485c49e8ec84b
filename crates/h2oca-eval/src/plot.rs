//! Plot plumbing: an embedded font (no system font libraries), PNG files written atomically.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

use crate::EvalError;

/// The font family every plot uses (DejaVu Sans, embedded).
pub const FONT: &str = "sans-serif";

pub(crate) fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for (style, bytes) in [
            (FontStyle::Normal, dejavu::sans::regular()),
            (FontStyle::Bold, dejavu::sans::bold()),
        ] {
            plotters::style::register_font(FONT, style, bytes)
                .unwrap_or_else(|_| panic!("the embedded DejaVu font is valid"));
        }
    });
}

/// Draws a `width x height` PNG at `path` with `draw`, through a temporary file in the same
/// folder renamed into place, so a failed drawing leaves no file behind.
pub fn png(
    path: &Path,
    (width, height): (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<(), String>,
) -> Result<(), EvalError> {
    register_fonts();
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp.png"));
    let fail = |why: String| {
        let _ = std::fs::remove_file(&tmp);
        EvalError::Draw {
            path: path.to_path_buf(),
            why,
        }
    };
    {
        let root = BitMapBackend::new(&tmp, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        draw(&root).map_err(fail)?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| fail(e.to_string()))
}
