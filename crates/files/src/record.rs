//! The data CSV: a header row of channel names, then one row per sample.
//!
//! - Channels are found by name, in any order; extra columns are ignored.
//! - A time column named `t` or `time` (any case) gives the sample times in seconds. It must
//!   increase with a uniform step: every step may differ from the mean step by at most
//!   [`TIME_STEP_TOLERANCE`] of it. Without a time column the sample time comes from the
//!   caller (`--dt`), and the first sample is at `t = 0`.
//! - Fields are trimmed; lines starting with `#` are comments; every value must be a finite
//!   number.

use std::path::{Path, PathBuf};
use thiserror::Error;

/// Largest allowed deviation of one time step from the mean step, as a fraction of it.
pub const TIME_STEP_TOLERANCE: f64 = 1e-3;

/// A record read from a data CSV: named channels of equal length.
#[derive(Debug, Clone)]
pub struct Record {
    /// Where the record came from (for messages).
    pub source: PathBuf,
    /// Channel names, in file order (the time column excluded).
    pub names: Vec<String>,
    /// One vector per channel.
    pub columns: Vec<Vec<f64>>,
    /// The time column, if the file has one.
    pub time: Option<Vec<f64>>,
}

/// Why a data CSV cannot be used.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RecordError {
    /// The file could not be opened or read.
    #[error("{path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is empty or has a header and no data rows.
    #[error("{path}: {what}; a data CSV needs a header row of channel names and at least one row of samples")]
    Empty {
        /// The file.
        path: PathBuf,
        /// `the file is empty` or `the file has a header but no data rows`.
        what: &'static str,
    },
    /// Two header columns share a name, or a header field is empty.
    #[error(
        "{path}: header column {column} is {problem}: {name:?}; give every column a distinct name"
    )]
    BadHeader {
        /// The file.
        path: PathBuf,
        /// 1-based column.
        column: usize,
        /// The name.
        name: String,
        /// `duplicated` or `empty`.
        problem: &'static str,
    },
    /// The file is not a data CSV at all (a JSON file given as a record).
    #[error("{path}: {what}")]
    NotCsv {
        /// The file.
        path: PathBuf,
        /// What it is instead.
        what: &'static str,
    },
    /// A row has a different number of fields from the header.
    #[error("{path}: line {line} has {found} fields but the header has {expected}; every row needs one value per column")]
    Ragged {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// Fields found.
        found: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// A field is not a number.
    #[error("{path}: line {line}, column {column:?}: {value:?} is not a number")]
    NotNumber {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// Column name.
        column: String,
        /// The field.
        value: String,
    },
    /// A field is NaN or infinite.
    #[error("{path}: line {line}, column {column:?}: {value:?} is not finite; remove or repair the sample (fdi does not interpolate)")]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// Column name.
        column: String,
        /// The field.
        value: String,
    },
    /// A channel the caller needs is not in the file.
    #[error("{path}: no column named {name:?} (the file has: {available}); check the channel names or the header")]
    MissingChannel {
        /// The file.
        path: PathBuf,
        /// The missing name.
        name: String,
        /// The file's column names, comma-separated.
        available: String,
    },
    /// No time column and no sample time given.
    #[error("{path}: no time column (`t` or `time`) and no sample time given")]
    NoTime {
        /// The file.
        path: PathBuf,
    },
    /// The time column does not strictly increase.
    #[error(
        "{path}: line {line}: time {time} does not increase from the previous row ({previous})"
    )]
    TimeNotIncreasing {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// This row's time.
        time: f64,
        /// The previous row's time.
        previous: f64,
    },
    /// The time column is not uniformly spaced.
    #[error("{path}: line {line}: time step {step} s differs from the sample time {median} s by more than {tol} of it; fdi needs uniformly sampled data (resample first)")]
    TimeNotUniform {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// The step ending at this line.
        step: f64,
        /// The sample time checked against: the median step of a record read alone, the
        /// detector's sample time when monitoring.
        median: f64,
        /// The tolerance used.
        tol: f64,
    },
    /// `--dt` disagrees with the time column.
    #[error(
        "{path}: the sample time given, {given} s, disagrees with the time column's step {found} s"
    )]
    DtConflict {
        /// The file.
        path: PathBuf,
        /// The sample time given.
        given: f64,
        /// The step of the time column.
        found: f64,
    },
    /// A MAT file that cannot be used.
    #[error("{path}: {message}")]
    Mat {
        /// The file.
        path: PathBuf,
        /// What is wrong and what to do.
        message: String,
    },
    /// The sample time given is not usable.
    #[error("sample time {0} is not a positive finite number of seconds")]
    BadDt(f64),
    /// A record has fewer samples than the step needs.
    #[error("{path}: {found} samples, but {needed} are needed ({why})")]
    TooShort {
        /// The file.
        path: PathBuf,
        /// Samples found.
        found: usize,
        /// Samples needed.
        needed: usize,
        /// What needs them.
        why: String,
    },
}

/// Why a time stamp does not follow the previous one at the sample time.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum TimeStepError {
    /// The time does not increase.
    #[error("time {time} does not increase from the previous sample's {previous}")]
    NotIncreasing {
        /// This sample's time.
        time: f64,
        /// The previous sample's time.
        previous: f64,
    },
    /// The step is off the sample time by more than [`TIME_STEP_TOLERANCE`] of it.
    #[error("time step {step} s differs from the sample time {reference} s by more than {TIME_STEP_TOLERANCE} of it")]
    NotUniform {
        /// The step ending at this sample.
        step: f64,
        /// The sample time it is checked against.
        reference: f64,
    },
}

/// The one rule for time stamps, in every reader and monitor (batch and stream alike): each
/// step `time - previous` is positive and within [`TIME_STEP_TOLERANCE`] of `reference`.
pub fn check_step(previous: f64, time: f64, reference: f64) -> Result<(), TimeStepError> {
    let step = time - previous;
    if step.is_nan() || step <= 0.0 {
        return Err(TimeStepError::NotIncreasing { time, previous });
    }
    if (step - reference).abs() > TIME_STEP_TOLERANCE * reference || reference.is_nan() {
        return Err(TimeStepError::NotUniform { step, reference });
    }
    Ok(())
}

/// True for the names the time column may have.
pub fn is_time_name(name: &str) -> bool {
    name.eq_ignore_ascii_case("t") || name.eq_ignore_ascii_case("time")
}

impl Record {
    /// Reads a data CSV, every column.
    pub fn read_csv(path: &Path) -> Result<Self, RecordError> {
        Self::read_csv_channels(path, None)
    }

    /// Reads the time column and the channels `wanted` (every column when `None`) of a data
    /// CSV. Other columns are skipped unparsed, so they may hold anything (a status text, a
    /// date). A wanted channel missing from the header is an error before any row is read.
    pub fn read_csv_channels(path: &Path, wanted: Option<&[String]>) -> Result<Self, RecordError> {
        let file = std::fs::File::open(path).map_err(|source| RecordError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_reader(std::io::BufReader::new(file), path, wanted)
    }

    /// Reads a data CSV from any reader; `path` names it in errors. See
    /// [`Record::read_csv_channels`].
    pub fn from_reader(
        reader: impl std::io::BufRead,
        path: &Path,
        wanted: Option<&[String]>,
    ) -> Result<Self, RecordError> {
        let (dialect, reader) = sniffed(reader, path)?;
        let mut rdr = csv_reader(reader, dialect);
        let header = match read_header(&mut rdr, path)? {
            Some(h) => h,
            None => {
                return Err(RecordError::Empty {
                    path: path.to_owned(),
                    what: "the file is empty",
                })
            }
        };
        let time_col = header.iter().position(|h| is_time_name(h));
        // (column index, name) of every channel kept.
        let kept: Vec<(usize, String)> = match wanted {
            None => header
                .iter()
                .enumerate()
                .filter(|(i, _)| Some(*i) != time_col)
                .map(|(i, h)| (i, h.clone()))
                .collect(),
            Some(names) => {
                let mut kept = Vec::with_capacity(names.len());
                for name in names {
                    kept.push((header_column(&header, name, path)?, name.clone()));
                }
                kept
            }
        };
        let mut columns = vec![Vec::new(); kept.len()];
        let mut time = time_col.map(|_| Vec::new());
        let mut row = csv::StringRecord::new();
        loop {
            match rdr.read_record(&mut row) {
                Ok(false) => break,
                Ok(true) => {}
                Err(e) => return Err(csv_error(e, path, header.len())),
            }
            let line = row.position().map_or(0, |p| p.line());
            if row.len() != header.len() {
                return Err(RecordError::Ragged {
                    path: path.to_owned(),
                    line,
                    found: row.len(),
                    expected: header.len(),
                });
            }
            if let (Some(tc), Some(t)) = (time_col, time.as_mut()) {
                t.push(dialect.parse(&row[tc], &header[tc], line, path)?);
            }
            for ((i, name), col) in kept.iter().zip(columns.iter_mut()) {
                col.push(dialect.parse(&row[*i], name, line, path)?);
            }
        }
        let len = time.as_ref().map_or_else(
            || columns.first().map_or(0, |c: &Vec<f64>| c.len()),
            |t| t.len(),
        );
        if len == 0 && (time.is_some() || !columns.is_empty()) {
            return Err(RecordError::Empty {
                path: path.to_owned(),
                what: "the file has a header but no data rows",
            });
        }
        Ok(Self {
            source: path.to_owned(),
            names: kept.into_iter().map(|(_, n)| n).collect(),
            columns,
            time,
        })
    }

    /// Reads a data file by its extension: MAT (`.mat`, see [`Record::read_mat`]) or CSV.
    pub fn read_any(
        path: &Path,
        wanted: Option<&[String]>,
        columns: Option<&[String]>,
    ) -> Result<Self, RecordError> {
        let is_mat = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("mat"));
        if is_mat {
            Self::read_mat(path, columns)
        } else if columns.is_some() {
            Err(RecordError::Mat { path: path.to_owned(), message: "column names are given for the matrix of a MAT file; a CSV names its columns in its header".into() })
        } else {
            Self::read_csv_channels(path, wanted)
        }
    }

    /// Reads a MATLAB MAT v5 file (compressed or not, as MATLAB's `save -v7` and scipy's
    /// `savemat` write): every real numeric vector (`1 x N` or `N x 1`, any numeric class)
    /// is a channel named after its variable, `t` or `time` the time column; or, with
    /// `columns`, the file's one two-dimensional matrix (`N x C` or `C x N`) gives one channel
    /// per name. Not supported: v7.3 (HDF5) files, complex data, structs and cell arrays
    /// (skipped), UFF 58.
    pub fn read_mat(path: &Path, columns: Option<&[String]>) -> Result<Self, RecordError> {
        let err = |message: String| RecordError::Mat {
            path: path.to_owned(),
            message,
        };
        let bytes = std::fs::read(path).map_err(|source| RecordError::Io {
            path: path.to_owned(),
            source,
        })?;
        if bytes.starts_with(b"MATLAB 7.3 MAT-file") {
            return Err(err("MAT v7.3 (HDF5) files are not supported; save with `save(..., '-v7')` in MATLAB or export a CSV".into()));
        }
        if !bytes.starts_with(b"MATLAB 5.0 MAT-file") {
            return Err(err(
                "not a MAT v5 file (no 'MATLAB 5.0 MAT-file' header)".into()
            ));
        }
        let mat = matfile::MatFile::parse(&bytes[..])
            .map_err(|e| err(format!("cannot parse the MAT file: {e}")))?;
        let real = |a: &matfile::Array| -> Result<Vec<f64>, RecordError> {
            use matfile::NumericData as N;
            let complex = || {
                err(format!(
                    "variable {:?} is complex; fdi reads real data",
                    a.name()
                ))
            };
            Ok(match a.data() {
                N::Double { real, imag } => {
                    if imag.is_some() {
                        return Err(complex());
                    }
                    real.clone()
                }
                N::Single { real, imag } => {
                    if imag.is_some() {
                        return Err(complex());
                    }
                    real.iter().map(|&v| f64::from(v)).collect()
                }
                N::Int8 { real, .. } => real.iter().map(|&v| f64::from(v)).collect(),
                N::UInt8 { real, .. } => real.iter().map(|&v| f64::from(v)).collect(),
                N::Int16 { real, .. } => real.iter().map(|&v| f64::from(v)).collect(),
                N::UInt16 { real, .. } => real.iter().map(|&v| f64::from(v)).collect(),
                N::Int32 { real, .. } => real.iter().map(|&v| f64::from(v)).collect(),
                N::UInt32 { real, .. } => real.iter().map(|&v| f64::from(v)).collect(),
                N::Int64 { real, .. } => real.iter().map(|&v| v as f64).collect(),
                N::UInt64 { real, .. } => real.iter().map(|&v| v as f64).collect(),
            })
        };
        let mut names = Vec::new();
        let mut cols: Vec<Vec<f64>> = Vec::new();
        match columns {
            None => {
                for a in mat.arrays() {
                    let size = a.size();
                    if size.len() == 2 && (size[0] == 1 || size[1] == 1) && size[0] * size[1] > 1 {
                        names.push(a.name().to_owned());
                        cols.push(real(a)?);
                    }
                }
                if names.is_empty() {
                    return Err(err("no numeric vector variables; store one vector per channel, or one matrix with its column names given".into()));
                }
            }
            Some(wanted) => {
                let matrices: Vec<&matfile::Array> = mat
                    .arrays()
                    .iter()
                    .filter(|a| a.size().len() == 2 && a.size()[0] > 1 && a.size()[1] > 1)
                    .collect();
                let [m] = matrices[..] else {
                    let found: Vec<&str> = matrices.iter().map(|a| a.name()).collect();
                    return Err(err(format!(
                        "column names were given, which needs exactly one matrix in the file; found {} ({})",
                        found.len(),
                        found.join(", ")
                    )));
                };
                let (r, c) = (m.size()[0], m.size()[1]);
                let data = real(m)?;
                // Column-major: element (i, j) at i + j r.
                let (len, by_columns) = if c == wanted.len() {
                    (r, true)
                } else if r == wanted.len() {
                    (c, false)
                } else {
                    return Err(err(format!(
                        "matrix {:?} is {r} x {c}, but {} channels were named for its columns",
                        m.name(),
                        wanted.len()
                    )));
                };
                for (j, name) in wanted.iter().enumerate() {
                    names.push(name.clone());
                    cols.push(
                        (0..len)
                            .map(|i| {
                                if by_columns {
                                    data[i + j * r]
                                } else {
                                    data[j + i * r]
                                }
                            })
                            .collect(),
                    );
                }
            }
        }
        let len = cols[0].len();
        for (n, c) in names.iter().zip(&cols) {
            if c.len() != len {
                return Err(err(format!(
                    "variable {n:?} has {} samples, {:?} has {len}",
                    c.len(),
                    names[0]
                )));
            }
            if let Some(k) = c.iter().position(|v| !v.is_finite()) {
                return Err(err(format!("variable {n:?}, sample {}: {} is not finite; remove or repair the sample (fdi does not interpolate)", k + 1, c[k])));
            }
        }
        for (k, n) in names.iter().enumerate() {
            if names[..k].contains(n)
                || (is_time_name(n) && names[..k].iter().any(|p| is_time_name(p)))
            {
                return Err(RecordError::BadHeader {
                    path: path.to_owned(),
                    column: k + 1,
                    name: n.clone(),
                    problem: "duplicated",
                });
            }
        }
        let time_idx = names.iter().position(|n| is_time_name(n));
        let time = time_idx.map(|i| {
            names.remove(i);
            cols.remove(i)
        });
        Ok(Self {
            source: path.to_owned(),
            names,
            columns: cols,
            time,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time
            .as_ref()
            .map_or_else(|| self.columns.first().map_or(0, Vec::len), Vec::len)
    }

    /// True when the record has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The channel called `name`.
    pub fn channel(&self, name: &str) -> Result<&[f64], RecordError> {
        match self.names.iter().position(|n| n == name) {
            Some(i) => Ok(&self.columns[i]),
            None => Err(RecordError::MissingChannel {
                path: self.source.clone(),
                name: name.to_owned(),
                available: self.names.join(", "),
            }),
        }
    }

    /// The channels called `names`, in that order.
    pub fn channels(&self, names: &[String]) -> Result<Vec<&[f64]>, RecordError> {
        names.iter().map(|n| self.channel(n)).collect()
    }

    /// Checks every step of the time column (if any) against the sample time `reference`
    /// with [`check_step`], the rule the row-by-row monitor applies.
    pub fn check_steps(&self, reference: f64) -> Result<(), RecordError> {
        let Some(t) = &self.time else { return Ok(()) };
        for (k, w) in t.windows(2).enumerate() {
            // Line numbers in messages count the header as line 1.
            let line = k as u64 + 3;
            match check_step(w[0], w[1], reference) {
                Ok(()) => {}
                Err(TimeStepError::NotIncreasing { time, previous }) => {
                    return Err(RecordError::TimeNotIncreasing {
                        path: self.source.clone(),
                        line,
                        time,
                        previous,
                    })
                }
                Err(TimeStepError::NotUniform { step, reference }) => {
                    return Err(RecordError::TimeNotUniform {
                        path: self.source.clone(),
                        line,
                        step,
                        median: reference,
                        tol: TIME_STEP_TOLERANCE,
                    })
                }
            }
        }
        Ok(())
    }

    /// The sample time and the time of the first sample: from the time column (checked for
    /// uniform spacing, and against `given` when both exist) or from `given` (first sample at 0).
    pub fn timing(&self, given: Option<f64>) -> Result<(f64, f64), RecordError> {
        if let Some(g) = given {
            if !(g.is_finite() && g > 0.0) {
                return Err(RecordError::BadDt(g));
            }
        }
        let Some(t) = &self.time else {
            return match given {
                Some(dt) => Ok((dt, 0.0)),
                None => Err(RecordError::NoTime {
                    path: self.source.clone(),
                }),
            };
        };
        if t.len() < 2 {
            return match given {
                Some(dt) => Ok((dt, t[0])),
                None => Err(RecordError::TooShort {
                    path: self.source.clone(),
                    found: t.len(),
                    needed: 2,
                    why: "two time stamps give the sample time, unless it is given".into(),
                }),
            };
        }
        // The median step is the reference, so that one gap is reported where it is; the
        // sample time is the mean step, the more precise for rounded time stamps.
        let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        let mid = steps.len() / 2;
        let median = *steps.select_nth_unstable_by(mid, f64::total_cmp).1;
        let mean = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
        self.check_steps(median)?;
        if let Some(g) = given {
            if (g - mean).abs() > TIME_STEP_TOLERANCE * mean {
                return Err(RecordError::DtConflict {
                    path: self.source.clone(),
                    given: g,
                    found: mean,
                });
            }
        }
        Ok((mean, t[0]))
    }
}

/// The CSV reader settings of every data file: `dialect`'s delimiter, `#` comments, strict
/// row lengths (a ragged row is an error). Fields are trimmed where they are used
/// ([`read_header`], [`Dialect::parse`]), not by the reader, which would copy every record to
/// do it.
pub fn csv_reader<R: std::io::Read>(reader: R, dialect: Dialect) -> csv::Reader<R> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .delimiter(dialect.delimiter)
        .trim(csv::Trim::None)
        .comment(Some(b'#'))
        .flexible(false)
        .from_reader(reader)
}

/// How a data CSV separates its fields and writes its decimals: comma-separated with decimal
/// points (what fdi writes), or as spreadsheets and data loggers set to a decimal-comma locale
/// export them, semicolon- or tab-separated, where a decimal comma is then read as a point
/// (`0,125` is `0.125`: the comma cannot be a separator there).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dialect {
    /// The field separator: `,`, `;` or a tab.
    pub delimiter: u8,
}

impl Dialect {
    /// Comma-separated, decimal points.
    pub const COMMA: Self = Self { delimiter: b',' };

    /// Whether a number may be written with a decimal comma: where the comma is no separator.
    pub fn decimal_comma(self) -> bool {
        self.delimiter != b','
    }

    /// The dialect of a header line: comma-separated where it holds a comma (outside
    /// quotes), else semicolon- or tab-separated where it holds one of those (the more
    /// frequent), else comma-separated (a file of one column).
    pub fn of_header(line: &[u8]) -> Self {
        let (mut commas, mut semicolons, mut tabs, mut quoted) = (0, 0, 0, false);
        for &b in line {
            match b {
                b'"' => quoted = !quoted,
                b',' if !quoted => commas += 1,
                b';' if !quoted => semicolons += 1,
                b'\t' if !quoted => tabs += 1,
                _ => {}
            }
        }
        let delimiter = if commas > 0 || semicolons + tabs == 0 {
            b','
        } else if semicolons >= tabs {
            b';'
        } else {
            b'\t'
        };
        Self { delimiter }
    }

    /// [`parse_field`] in this dialect: with decimal commas, a field with one comma and no
    /// point reads as the same digits with a point.
    pub fn parse(
        self,
        field: &str,
        column: &str,
        line: u64,
        path: &Path,
    ) -> Result<f64, RecordError> {
        if self.decimal_comma() {
            let f = field.trim();
            if f.bytes().filter(|&b| b == b',').count() == 1 && !f.contains('.') {
                // The point put in on the stack: no allocation per field of a record.
                let mut buf = [0u8; 64];
                let pointed = match buf.get_mut(..f.len()) {
                    Some(b) => {
                        b.copy_from_slice(f.as_bytes());
                        b.iter_mut().filter(|c| **c == b',').for_each(|c| *c = b'.');
                        // An ASCII byte for another: still UTF-8.
                        std::borrow::Cow::Borrowed(std::str::from_utf8(b).unwrap_or(f))
                    }
                    None => std::borrow::Cow::Owned(f.replace(',', ".")),
                };
                return parse_field(&pointed, column, line, path).map_err(|e| {
                    match e {
                        // The field as written, in the message.
                        RecordError::NotNumber {
                            path, line, column, ..
                        } => RecordError::NotNumber {
                            path,
                            line,
                            column,
                            value: f.to_owned(),
                        },
                        other => other,
                    }
                });
            }
        }
        parse_field(field, column, line, path)
    }
}

/// What [`sniffed`] hands back to read: the bytes it looked at, then the rest.
pub type Replayed<R> = std::io::Chain<std::io::Cursor<Vec<u8>>, R>;

/// The dialect of the data CSV `reader` holds ([`Dialect::of_header`] of its first line that
/// is not a `#` comment), and a reader of the same bytes from the start. `path` names it in
/// errors.
pub fn sniffed<R: std::io::BufRead>(
    mut reader: R,
    path: &Path,
) -> Result<(Dialect, Replayed<R>), RecordError> {
    let mut head = Vec::new();
    let dialect = loop {
        let start = head.len();
        let read = reader
            .read_until(b'\n', &mut head)
            .map_err(|source| RecordError::Io {
                path: path.to_owned(),
                source,
            })?;
        let line = &head[start..];
        if read == 0 {
            break Dialect::COMMA;
        }
        if !line.starts_with(b"#") {
            break Dialect::of_header(line);
        }
    };
    use std::io::Read;
    Ok((dialect, std::io::Cursor::new(head).chain(reader)))
}

/// The column of channel `name` in `header` (never the time column), or an error that
/// lists the channels the file has.
pub fn header_column(header: &[String], name: &str, path: &Path) -> Result<usize, RecordError> {
    match header.iter().position(|h| h == name) {
        Some(i) if !is_time_name(&header[i]) => Ok(i),
        _ => Err(RecordError::MissingChannel {
            path: path.to_owned(),
            name: name.to_owned(),
            available: header
                .iter()
                .filter(|h| !is_time_name(h))
                .cloned()
                .collect::<Vec<_>>()
                .join(", "),
        }),
    }
}

/// Reads and checks the header row (`None` for an empty input).
pub fn read_header<R: std::io::Read>(
    rdr: &mut csv::Reader<R>,
    path: &Path,
) -> Result<Option<Vec<String>>, RecordError> {
    let mut row = csv::StringRecord::new();
    match rdr.read_record(&mut row) {
        Ok(false) => return Ok(None),
        Ok(true) => {}
        Err(e) => return Err(csv_error(e, path, 0)),
    }
    let header: Vec<String> = row.iter().map(|h| h.trim().to_owned()).collect();
    // A model or detector file given where a record was expected.
    if header.first().is_some_and(|h| h.starts_with('{')) {
        return Err(RecordError::NotCsv {
            path: path.to_owned(),
            what: "it is JSON (a model or detector file?), not a data CSV: a record starts with a header row of channel names",
        });
    }
    for (i, h) in header.iter().enumerate() {
        let problem = if h.is_empty() {
            Some("empty")
        } else if header[..i].contains(h)
            || (is_time_name(h) && header[..i].iter().any(|p| is_time_name(p)))
        {
            Some("duplicated")
        } else {
            None
        };
        if let Some(problem) = problem {
            return Err(RecordError::BadHeader {
                path: path.to_owned(),
                column: i + 1,
                name: h.clone(),
                problem,
            });
        }
    }
    Ok(Some(header))
}

/// Parses one field of column `column` at `line`: a finite number, or an error that says
/// which and why.
pub fn parse_field(field: &str, column: &str, line: u64, path: &Path) -> Result<f64, RecordError> {
    let field = field.trim();
    let x: f64 = field.parse().map_err(|_| RecordError::NotNumber {
        path: path.to_owned(),
        line,
        column: column.to_owned(),
        value: field.to_owned(),
    })?;
    if !x.is_finite() {
        return Err(RecordError::NonFinite {
            path: path.to_owned(),
            line,
            column: column.to_owned(),
            value: field.to_owned(),
        });
    }
    Ok(x)
}

/// Maps a csv crate error to a record error.
pub fn csv_error(e: csv::Error, path: &Path, expected: usize) -> RecordError {
    let line = e.position().map_or(0, |p| p.line());
    match e.into_kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => RecordError::Ragged {
            path: path.to_owned(),
            line,
            found: len as usize,
            expected: if expected > 0 {
                expected
            } else {
                expected_len as usize
            },
        },
        csv::ErrorKind::Utf8 { .. } => RecordError::Io {
            path: path.to_owned(),
            source: std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("line {line} is not UTF-8 text; is this a binary file? (MAT files are read by their .mat extension)"),
            ),
        },
        csv::ErrorKind::Io(source) => RecordError::Io {
            path: path.to_owned(),
            source,
        },
        other => RecordError::Io {
            path: path.to_owned(),
            source: std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("line {line}: {other:?}"),
            ),
        },
    }
}

/// Shortest decimal form that reads back to the same `f64` (`1e-17`, `0.25`, `3.0`).
/// Non-finite values are written as `NaN`/`inf` so that a reader rejects them loudly;
/// fdi's own outputs never contain them.
pub fn format_number(buf: &mut ryu::Buffer, v: f64) -> &str {
    if v.is_finite() {
        buf.format_finite(v)
    } else if v.is_nan() {
        "NaN"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

/// Writes a CSV with a header and one row per sample, full precision (shortest round-trip
/// decimal form), atomically.
pub fn write_csv(path: &Path, header: &[String], columns: &[&[f64]]) -> std::io::Result<()> {
    crate::atomic::write_with(path, |w| write_csv_to(w, header, columns))
}

/// Writes the CSV of [`write_csv`] to any writer.
pub fn write_csv_to(
    w: &mut dyn std::io::Write,
    header: &[String],
    columns: &[&[f64]],
) -> std::io::Result<()> {
    writeln!(w, "{}", header.join(","))?;
    let len = columns.first().map_or(0, |c| c.len());
    let mut line = String::new();
    let mut buf = ryu::Buffer::new();
    for k in 0..len {
        line.clear();
        for (j, c) in columns.iter().enumerate() {
            if j > 0 {
                line.push(',');
            }
            // A value that does not exist (NaN) is an empty field, never the text "NaN".
            if !c[k].is_nan() {
                line.push_str(format_number(&mut buf, c[k]));
            }
        }
        line.push('\n');
        w.write_all(line.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Record, RecordError> {
        Record::from_reader(text.as_bytes(), Path::new("d.csv"), None)
    }

    #[test]
    fn reads_channels_by_name_in_any_order() {
        // Names and values are trimmed of blanks and tabs.
        let r = parse("y1, t ,u1\n1,0,3\n2, 0.1 ,\t4\n# a comment\n5,0.2,6\n").unwrap();
        assert_eq!(r.names, vec!["y1", "u1"]);
        assert_eq!(r.channel("u1").unwrap(), &[3.0, 4.0, 6.0]);
        let (dt, t0) = r.timing(None).unwrap();
        assert!((dt - 0.1).abs() < 1e-15 && t0 == 0.0);
    }

    /// Semicolon- and tab-separated files, with decimal commas or points, read as the
    /// comma-separated one (comment lines before the header too); a header with a comma is
    /// comma-separated whatever else it holds (a semicolon in a quoted name).
    #[test]
    fn reads_semicolon_and_tab_separated_files_with_decimal_commas() {
        let want = parse("t,u,y\n0,1.5,-2\n0.25,2,3e-3\n0.5,-0.125,4\n").unwrap();
        for text in [
            "t;u;y\n0;1,5;-2\n0,25;2;3e-3\n0,5;-0,125;4\n",
            "t;u;y\n0;1.5;-2\n0.25;2;3e-3\n0.5;-0.125;4\n",
            "# logger export\n#\nt\tu\ty\n0\t1,5\t-2\n0,25\t2\t3e-3\n0,5\t-0,125\t4\n",
            "t\tu\ty\r\n0\t1.5\t-2\r\n0.25\t2\t3e-3\r\n0.5\t-0.125\t4\r\n",
        ] {
            let r = parse(text).unwrap();
            assert_eq!(r.names, want.names, "{text:?}");
            assert_eq!(r.columns, want.columns, "{text:?}");
            assert_eq!(r.time, want.time, "{text:?}");
        }
        let semicolons = Dialect::of_header(b"t;u;y\n");
        assert!(semicolons.delimiter == b';' && semicolons.decimal_comma());
        assert_eq!(Dialect::of_header(b"t\tu\ty\n").delimiter, b'\t');
        assert_eq!(Dialect::of_header(b"t,\"u;1\",y\n"), Dialect::COMMA);
        assert_eq!(Dialect::of_header(b"y\n"), Dialect::COMMA);
        // In a comma-separated file a decimal comma is a field separator: a ragged row.
        assert!(matches!(
            parse("t,y\n0,1,5\n"),
            Err(RecordError::Ragged { line: 2, .. })
        ));
        // Text is still no number, named as written; two commas are no decimal comma.
        let msg = parse("t;y\n0;1,5\n0,1;1,2,3\n").unwrap_err().to_string();
        assert!(msg.contains("line 3") && msg.contains("1,2,3"), "{msg}");
        let msg = parse("t;y\n0;1,5\n0,1;abc\n").unwrap_err().to_string();
        assert!(msg.contains("line 3") && msg.contains("abc"), "{msg}");
    }

    #[test]
    fn names_the_line_and_column_of_bad_fields() {
        let msg = parse("t,y\n0,1\n0.1,abc\n").unwrap_err().to_string();
        assert!(
            msg.contains("line 3") && msg.contains("\"y\"") && msg.contains("abc"),
            "{msg}"
        );
        let msg = parse("t,y\n0,1\n0.1,NaN\n").unwrap_err().to_string();
        assert!(msg.contains("not finite"), "{msg}");
        let err = parse("t,y\n0,1\n0.1\n").unwrap_err();
        assert!(
            matches!(
                err,
                RecordError::Ragged {
                    line: 3,
                    found: 1,
                    expected: 2,
                    ..
                }
            ),
            "{err}"
        );
    }

    /// A JSON file (a model or a detector) given as a record is named for what it is.
    #[test]
    fn a_json_file_is_no_record() {
        let msg = parse("{\"dt\": 0.1, \"a\": [[0.5]]}\n")
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("it is JSON") && msg.contains("not a data CSV"),
            "{msg}"
        );
    }

    #[test]
    fn rejects_empty_files_and_bad_headers() {
        assert!(matches!(parse(""), Err(RecordError::Empty { .. })));
        assert!(matches!(parse("t,y\n"), Err(RecordError::Empty { .. })));
        assert!(matches!(
            parse("t,y,y\n0,1,2\n"),
            Err(RecordError::BadHeader { column: 3, .. })
        ));
        assert!(matches!(
            parse("t,time\n0,1\n"),
            Err(RecordError::BadHeader { column: 2, .. })
        ));
    }

    #[test]
    fn checks_the_time_column() {
        let r = parse("t,y\n0,1\n0.1,1\n0.2,1\n0.4,1\n0.5,1\n").unwrap();
        assert!(matches!(
            r.timing(None),
            Err(RecordError::TimeNotUniform { line: 5, .. })
        ));
        let r = parse("t,y\n0,1\n0.1,1\n0.1,1\n").unwrap();
        assert!(matches!(
            r.timing(None),
            Err(RecordError::TimeNotIncreasing { line: 4, .. })
        ));
        let r = parse("t,y\n0,1\n0.1,1\n0.2,1\n").unwrap();
        assert!(matches!(
            r.timing(Some(0.2)),
            Err(RecordError::DtConflict { .. })
        ));
        let r = parse("y\n1\n2\n").unwrap();
        assert!(matches!(r.timing(None), Err(RecordError::NoTime { .. })));
        assert_eq!(r.timing(Some(0.01)).unwrap(), (0.01, 0.0));
    }

    #[test]
    fn columns_not_asked_for_are_not_parsed() {
        let wanted = ["b".to_string()];
        let r = Record::from_reader(
            "t,a,b\n0,ok,2\n1,fine,3\n".as_bytes(),
            Path::new("d.csv"),
            Some(&wanted),
        )
        .unwrap();
        assert_eq!(r.channel("b").unwrap(), &[2.0, 3.0]);
        let wanted = ["c".to_string()];
        let err = Record::from_reader(
            "t,a,b\n0,1,2\n".as_bytes(),
            Path::new("d.csv"),
            Some(&wanted),
        )
        .unwrap_err();
        assert!(matches!(err, RecordError::MissingChannel { .. }), "{err}");
    }

    #[test]
    fn missing_channel_lists_what_exists() {
        let r = parse("t,a,b\n0,1,2\n").unwrap();
        let msg = r.channel("c").unwrap_err().to_string();
        assert!(msg.contains("\"c\"") && msg.contains("a, b"), "{msg}");
    }

    #[test]
    fn write_then_read_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.csv");
        let t = [0.0, 0.1, 0.2];
        let y = [1.0 / 3.0, -2.5e-17, 1e300];
        write_csv(&p, &["t".into(), "y".into()], &[&t, &y]).unwrap();
        let r = Record::read_csv(&p).unwrap();
        assert_eq!(r.channel("y").unwrap(), &y);
    }
}
