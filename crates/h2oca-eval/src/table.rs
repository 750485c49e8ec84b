//! CSV tables through one writer: written whole and atomically, read back typed.

use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::EvalError;

/// Writes `rows` (their field names as the header) to `path`.
pub fn write_csv<T: Serialize>(path: &Path, rows: &[T]) -> Result<(), EvalError> {
    finish(path, |w| rows.iter().try_for_each(|row| w.serialize(row)))
}

/// Writes a header and rows of cells, each already formatted, to `path`.
pub fn write_records<R, C>(
    path: &Path,
    header: &[&str],
    rows: impl IntoIterator<Item = R>,
) -> Result<(), EvalError>
where
    R: IntoIterator<Item = C>,
    C: AsRef<[u8]>,
{
    finish(path, |w| {
        w.write_record(header)?;
        rows.into_iter().try_for_each(|row| w.write_record(row))
    })
}

/// Writes a header and rows of numbers (a figure's data) to `path`.
pub fn write_numbers(
    path: &Path,
    header: &[&str],
    rows: impl IntoIterator<Item = Vec<f64>>,
) -> Result<(), EvalError> {
    write_records(
        path,
        header,
        rows.into_iter()
            .map(|r| r.iter().map(f64::to_string).collect::<Vec<_>>()),
    )
}

/// The rows of the CSV file at `path`, by its header's names; `expected` names the columns in
/// the error of a row that does not fit.
pub fn read_csv<T: DeserializeOwned>(path: &Path, expected: &str) -> Result<Vec<T>, EvalError> {
    let text = std::fs::read(path).map_err(|reason| h2oca_io::IoError::Io {
        path: path.to_path_buf(),
        reason,
    })?;
    csv::Reader::from_reader(text.as_slice())
        .deserialize()
        .enumerate()
        .map(|(i, row)| {
            row.map_err(|_| EvalError::Table {
                path: path.to_path_buf(),
                why: format!("line {}: expected {expected}", i + 2),
            })
        })
        .collect()
}

/// Fills a CSV writer with `fill` and puts the text at `path` atomically.
fn finish(
    path: &Path,
    fill: impl FnOnce(&mut csv::Writer<Vec<u8>>) -> csv::Result<()>,
) -> Result<(), EvalError> {
    let failed = |why: String| EvalError::Table {
        path: path.to_path_buf(),
        why: format!("writing the table: {why}"),
    };
    let mut writer = csv::Writer::from_writer(Vec::new());
    fill(&mut writer).map_err(|e| failed(e.to_string()))?;
    let bytes = writer.into_inner().map_err(|e| failed(e.to_string()))?;
    Ok(h2oca_io::write_atomic(path, |w| {
        std::io::Write::write_all(w, &bytes)
    })?)
}
