//! The model file: a [`StateSpace`] as JSON.
//!
//! ```json
//! {"dt": 0.1, "inputs": ["u1"], "outputs": ["y1"],
//!  "a": [[0.9]], "b": [[1.0]], "c": [[1.0]], "d": [[0.0]]}
//! ```
//!
//! Matrices are row-major nested arrays: `a` is `n x n`, `b` is `n x r`, `c` is `q x n`,
//! `d` is `q x r`, with `r = inputs.len()` and `q = outputs.len()`. For `n = 0`, `a` and `b`
//! are `[]` and `c` is a list of `q` empty rows. Any other field (metadata, diagnostics) is
//! allowed, read into [`ModelFile::extra`] and written back unchanged. An optional
//! `"version"` field, when present, must be [`MODEL_FILE_VERSION`].

use crate::atomic;
use faer::Mat;
use lti::{ModelError, StateSpace};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The model-file format version this crate reads and writes.
pub const MODEL_FILE_VERSION: u64 = 1;

/// A model file: the model and the extra fields beside it.
#[derive(Debug, Clone)]
pub struct ModelFile {
    /// The model.
    pub model: StateSpace,
    /// Every other top-level field of the file, kept in order.
    pub extra: serde_json::Map<String, serde_json::Value>,
}

/// Why a model file could not be read or written.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ModelFileError {
    /// The file could not be opened, read or written.
    #[error("{path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not JSON of the model-file shape (a missing field, a wrong type).
    #[error("{path}: not a valid model file: {message} (a model file needs \"dt\", \"inputs\", \"outputs\", \"a\", \"b\", \"c\", \"d\"; their layout is in fdi's documentation, docs/file-formats.md of its repository)")]
    Json {
        /// The file.
        path: PathBuf,
        /// What serde_json reported, with line and column.
        message: String,
    },
    /// A matrix row has the wrong number of entries.
    #[error(
        "{path}: field \"{field}\" row {row} has {found} entries, expected {expected} ({why})"
    )]
    RowLength {
        /// The file.
        path: PathBuf,
        /// `a`, `b`, `c` or `d`.
        field: &'static str,
        /// Row, 0-based.
        row: usize,
        /// Entries found.
        found: usize,
        /// Entries expected.
        expected: usize,
        /// Where the expectation comes from.
        why: &'static str,
    },
    /// The matrices, sample time or names are inconsistent.
    #[error("{path}: {error}")]
    Model {
        /// The file.
        path: PathBuf,
        /// What is wrong (part of this message, so not a separate cause).
        error: ModelError,
    },
    /// The file declares a format version this build does not know.
    #[error("{path}: model-file version {found} is not supported (this fdi reads version {MODEL_FILE_VERSION}); upgrade fdi or rewrite the file")]
    Version {
        /// The file.
        path: PathBuf,
        /// The version found.
        found: serde_json::Value,
    },
}

#[derive(Serialize, Deserialize)]
struct Raw {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    version: Option<serde_json::Value>,
    dt: f64,
    inputs: Vec<String>,
    outputs: Vec<String>,
    a: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    c: Vec<Vec<f64>>,
    d: Vec<Vec<f64>>,
    #[serde(flatten)]
    extra: serde_json::Map<String, serde_json::Value>,
}

/// Row-major nested arrays from a matrix.
pub fn to_rows(m: &Mat<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// A matrix from row-major nested arrays, each row of `cols` entries.
///
/// Returns `Err((row, found))` for the first row of the wrong length.
pub fn from_rows(rows: &[Vec<f64>], cols: usize) -> Result<Mat<f64>, (usize, usize)> {
    if let Some((i, row)) = rows.iter().enumerate().find(|(_, row)| row.len() != cols) {
        return Err((i, row.len()));
    }
    Ok(Mat::from_fn(rows.len(), cols, |i, j| rows[i][j]))
}

impl ModelFile {
    /// A model file with no extra fields.
    pub fn new(model: StateSpace) -> Self {
        Self {
            model,
            extra: serde_json::Map::new(),
        }
    }

    /// Parses a model file from JSON text; `path` names it in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Self, ModelFileError> {
        let raw: Raw = serde_json::from_str(text).map_err(|e| ModelFileError::Json {
            path: path.to_owned(),
            message: match serde_json::from_str::<serde_json::Value>(text) {
                // A detector file given where its model was expected.
                Ok(v) if v.get("format").and_then(|f| f.as_str()) == Some("fdi-detector") => {
                    format!("it is a detector file (\"format\": \"fdi-detector\"), not a model: give the model file it was made from (what `fdi identify --out` or `fdi design --model-out` wrote) ({e})")
                }
                _ => e.to_string(),
            },
        })?;
        if let Some(v) = &raw.version {
            if v.as_u64() != Some(MODEL_FILE_VERSION) {
                return Err(ModelFileError::Version {
                    path: path.to_owned(),
                    found: v.clone(),
                });
            }
        }
        let (n, r, q) = (raw.a.len(), raw.inputs.len(), raw.outputs.len());
        let matrix = |field: &'static str,
                      rows: &[Vec<f64>],
                      expected_rows: usize,
                      cols: usize,
                      why: &'static str| {
            if rows.len() != expected_rows {
                return Err(ModelFileError::Model {
                    path: path.to_owned(),
                    error: ModelError::Shape {
                        name: field,
                        rows: rows.len(),
                        cols: rows.first().map_or(cols, |r| r.len()),
                        expected_rows,
                        expected_cols: cols,
                        why,
                    },
                });
            }
            from_rows(rows, cols).map_err(|(row, found)| ModelFileError::RowLength {
                path: path.to_owned(),
                field,
                row,
                found,
                expected: cols,
                why,
            })
        };
        let a = matrix("a", &raw.a, n, n, "a is n x n, n = number of rows of a")?;
        let b = matrix("b", &raw.b, n, r, "b is n x r, one column per input")?;
        let c = matrix("c", &raw.c, q, n, "c is q x n, one row per output")?;
        let d = matrix("d", &raw.d, q, r, "d is q x r")?;
        let model =
            StateSpace::new(a, b, c, d, raw.dt, raw.inputs, raw.outputs).map_err(|error| {
                ModelFileError::Model {
                    path: path.to_owned(),
                    error,
                }
            })?;
        Ok(Self {
            model,
            extra: raw.extra,
        })
    }

    /// The standard errors of `D` the file carries (`identification.direct_term_se`,
    /// written by identification), for the synthesis's direct-term test; `None` for a model
    /// without them (exact, or from another tool) or whose entry is not `q` rows of `r`
    /// numbers.
    pub fn direct_term_se(&self) -> Option<Vec<Vec<f64>>> {
        let se: Vec<Vec<f64>> = self
            .extra
            .get("identification")?
            .get("direct_term_se")
            .and_then(|v| serde_json::from_value(v.clone()).ok())?;
        let (q, r) = (self.model.q(), self.model.r());
        (se.len() == q && se.iter().all(|row| row.len() == r)).then_some(se)
    }

    /// The operating point the model was identified about (`operating_point`, written by
    /// identification), when the file has one of its channels' shape.
    pub fn operating_point(&self) -> Option<lti::offsets::OperatingPoint> {
        crate::operating_point::from_value(self.extra.get("operating_point")?)
            .filter(|op| op.fits(self.model.r(), self.model.q()))
    }

    /// Reads and parses a model file.
    pub fn read(path: &Path) -> Result<Self, ModelFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| ModelFileError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_json(&text, path)
    }

    /// The file's JSON text (pretty-printed, with `"version"` first).
    pub fn to_json(&self) -> String {
        let m = &self.model;
        let mut extra = self.extra.clone();
        extra.remove("version");
        let raw = Raw {
            version: Some(MODEL_FILE_VERSION.into()),
            dt: m.dt(),
            inputs: m.inputs().to_vec(),
            outputs: m.outputs().to_vec(),
            a: to_rows(m.a()),
            b: to_rows(m.b()),
            c: to_rows(m.c()),
            d: to_rows(m.d()),
            extra,
        };
        // Serialising plain data with finite numbers cannot fail.
        serde_json::to_string_pretty(&raw).unwrap_or_default() + "\n"
    }

    /// Writes the file atomically (temporary file, then rename).
    pub fn write(&self, path: &Path) -> Result<(), ModelFileError> {
        atomic::write_string(path, &self.to_json()).map_err(|source| ModelFileError::Io {
            path: path.to_owned(),
            source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HAND_WRITTEN: &str = r#"{"dt": 0.5, "inputs": ["f"], "outputs": ["x", "v"],
        "a": [[1, 0.5], [0, 1]], "b": [[0.125], [0.5]], "c": [[1, 0], [0, 1]], "d": [[0], [0]],
        "note": {"from": "matlab"}}"#;

    #[test]
    fn reads_a_hand_written_file_and_keeps_extra_fields() {
        let f = ModelFile::from_json(HAND_WRITTEN, Path::new("m.json")).unwrap();
        assert_eq!(f.model.n(), 2);
        assert_eq!(f.model.b()[(0, 0)], 0.125);
        assert_eq!(f.extra["note"]["from"], "matlab");
        let back = ModelFile::from_json(&f.to_json(), Path::new("m.json")).unwrap();
        assert_eq!(back.model.a()[(0, 1)], 0.5);
        assert_eq!(back.extra["note"]["from"], "matlab");
    }

    #[test]
    fn reports_the_field_and_row_of_a_short_row() {
        let text = HAND_WRITTEN.replace("[[0.125], [0.5]]", "[[0.125], []]");
        let err = ModelFile::from_json(&text, Path::new("m.json")).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("\"b\" row 1 has 0 entries, expected 1"),
            "{msg}"
        );
    }

    /// A detector file given for its model is named for what it is.
    #[test]
    fn a_detector_file_is_no_model() {
        let text = r#"{"format": "fdi-detector", "version": 1, "horizon": 3, "actuators": []}"#;
        let msg = ModelFile::from_json(text, Path::new("d.json"))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("it is a detector file") && msg.contains("fdi identify --out"),
            "{msg}"
        );
        let msg = ModelFile::from_json("{\"dt\": 1}", Path::new("m.json"))
            .unwrap_err()
            .to_string();
        assert!(!msg.contains("detector"), "{msg}");
    }

    #[test]
    fn reports_a_missing_field_and_an_unknown_version() {
        let text = HAND_WRITTEN.replace("\"dt\": 0.5,", "");
        let msg = ModelFile::from_json(&text, Path::new("m.json"))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("missing field `dt`"), "{msg}");
        let text = HAND_WRITTEN.replace("\"dt\"", "\"version\": 7, \"dt\"");
        let err = ModelFile::from_json(&text, Path::new("m.json")).unwrap_err();
        assert!(matches!(err, ModelFileError::Version { .. }));
    }

    #[test]
    fn reports_mismatched_row_counts() {
        let text = HAND_WRITTEN.replace("\"d\": [[0], [0]]", "\"d\": [[0]]");
        let msg = ModelFile::from_json(&text, Path::new("m.json"))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("matrix `d` is 1x1, expected 2x1"), "{msg}");
    }
}
