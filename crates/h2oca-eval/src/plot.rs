//! Plot plumbing: an embedded font (no system font libraries), PNG files written atomically.

use std::path::Path;
use std::sync::Once;

use plotters::backend::DrawingBackend;
use plotters::drawing::DrawingAreaErrorKind;
use plotters::prelude::*;
use thiserror::Error;

use crate::EvalError;

/// What plotters reports when drawing on a bitmap fails.
pub type PlottersError =
    DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;

/// Why a plot was not drawn ([`EvalError::Plot`] names the file).
#[derive(Debug, Error)]
pub enum DrawError {
    #[error(transparent)]
    Plotters(#[from] PlottersError),
    /// The drawn file could not be put in place.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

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
/// folder renamed into place, so a failed drawing leaves no file behind. `draw` fails with
/// plotters' error ([`PlottersError`], `?` as it comes).
pub fn png<E: Into<DrawError>>(
    path: &Path,
    (width, height): (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<(), E>,
) -> Result<(), EvalError> {
    register_fonts();
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp.png"));
    let fail = |why: DrawError| {
        let _ = std::fs::remove_file(&tmp);
        EvalError::Plot {
            path: path.to_path_buf(),
            why,
        }
    };
    {
        let root = BitMapBackend::new(&tmp, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.into()))?;
        draw(&root).map_err(|e| fail(e.into()))?;
        root.present().map_err(|e| fail(e.into()))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| fail(e.into()))
}
