//! Command-line arguments.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Actuator failure detection with the interaction-matrix method: identify a model from
/// healthy records, synthesize one detection equation per actuator, monitor test runs.
#[derive(Debug, Parser)]
#[command(name = "fdi", version, about, long_about = None)]
#[command(
    after_help = "Examples:\n  fdi demo\n  fdi simulate smd --faulty --out run.csv --model-out model.json\n  fdi synthesize model.json --out detector.json\n  fdi monitor detector.json run.csv --out residuals.csv"
)]
pub struct Cli {
    /// No progress bars (they are shown on standard error only when it is a terminal).
    #[arg(long, short, global = true, display_order = 1000)]
    pub quiet: bool,
    /// More diagnostics (condition numbers, singular values used, whiteness of the
    /// observer's prediction error, the wall-clock time of each stage, every physical-mode
    /// column and every pole of the realized model).
    #[arg(long, short, global = true, action = clap::ArgAction::Count, display_order = 1001)]
    pub verbose: u8,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one of the built-in test beds and write its record (data CSV).
    #[command(
        after_help = "Example:\n  fdi simulate smd --faulty --noise 0.001 --seed 3 --out run.csv --model-out model.json"
    )]
    Simulate(SimulateArgs),
    /// Identify a state-space model from healthy input/output records (OKID + ERA).
    #[command(
        after_help = "Example:\n  fdi identify healthy.csv --inputs u1,u2,u3 --outputs y1,y2,y3 --order 6 --out model.json"
    )]
    Identify(IdentifyArgs),
    /// From healthy records to a calibrated detector: search the identification settings,
    /// score each on held-out healthy data, keep the best (identify + synthesize + calibrate).
    #[command(
        after_help = "Scores: a candidate's contrast is, per actuator, the RMS of its signature (its command through the detector's input polynomial) over the RMS of its residual, on healthy data the model was not identified from: how many times its healthy residual level a total failure would show. A candidate's score is its worst actuator's.\n\nExample:\n  fdi design healthy1.csv healthy2.csv --inputs u1,u2 --outputs a1,a4 --out detector.json --model-out model.json --plot design.png"
    )]
    Design(DesignArgs),
    /// Build the detection equations (one per actuator) from a model file.
    #[command(
        after_help = "Example:\n  fdi synthesize model.json --horizon 6 --out detector.json"
    )]
    Synthesize(SynthesizeArgs),
    /// Run the detection equations over a record and write the residuals.
    #[command(
        after_help = "Example:\n  fdi monitor detector.json run.csv --out residuals.csv --plot residuals.png"
    )]
    Monitor(MonitorArgs),
    /// Run the paper's experiment end to end on a built-in test bed and print a report.
    #[command(
        after_help = "Examples:\n  fdi demo\n  fdi demo --out-dir demo\n  fdi demo --testbed smd"
    )]
    Demo(DemoArgs),
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Test bed: `smd`, the paper's three-mass system (Section III), or `truss`, the
    /// eight-bay truss (Section IV).
    #[arg(value_enum)]
    pub testbed: Testbed,
    /// Data CSV to write (columns t, the commanded inputs u1.., the outputs: y1..y3 for smd,
    /// a1..a4 for the truss).
    #[arg(long, value_name = "DATA.csv")]
    pub out: PathBuf,
    /// Also write the exact discrete model (model file).
    #[arg(long, value_name = "MODEL.json")]
    pub model_out: Option<PathBuf>,
    /// Apply the paper's failure profile (smd: Fig. 2; truss: shaker 1 off 20-40 s, shaker 2
    /// off 10-15 s and 30-40 s): failed actuators apply no force, their command goes on.
    #[arg(long)]
    pub faulty: bool,
    /// A partial or total actuator fault, INPUT:START-END[:FRACTION] (seconds; FRACTION of
    /// the command delivered, default 0 = off; -1 = wired backwards), e.g. u1:10-20:0.5;
    /// repeat the flag for several. Added to --faulty's profile if both are given.
    #[arg(long, value_name = "FAULT")]
    pub fault: Vec<String>,
    /// A sensor fault (truss), SENSOR:START-END:KIND with KIND gain=G (reads G times the
    /// truth), dead (reads only noise), stuck (holds its value), offset=V (adds V), clip=V (clipped to plus or minus V) or dropout
    /// (empty fields), e.g. a2:10-20:gain=0.3; repeat the flag for several.
    #[arg(long, value_name = "FAULT")]
    pub sensor_fault: Vec<String>,
    /// Output (sensor) noise, as a fraction of each output's RMS (0.01 is 1%); default 0 for
    /// smd, 0.01 for the truss.
    #[arg(long, value_name = "F")]
    pub noise: Option<f64>,
    /// Force-transducer noise on the recorded inputs, fraction of their RMS (truss only;
    /// default 0.01).
    #[arg(long, value_name = "F")]
    pub force_noise: Option<f64>,
    /// Band limit of the shaker forces, Hz (truss only; 4th-order Butterworth low-pass).
    #[arg(long, value_name = "HZ")]
    pub band: Option<f64>,
    /// Also write the fault intervals and the FE modes (truss) as JSON.
    #[arg(long, value_name = "TRUTH.json")]
    pub truth_out: Option<PathBuf>,
    /// Every natural frequency of the test bed times S (every stiffness times S^2, damping
    /// ratios and mode shapes kept: a warm day is about 0.98-0.995), e.g. 0.99
    #[arg(long, value_name = "S")]
    pub frequency_scale: Option<f64>,
    /// A truss member at FACTOR of its stiffness, MEMBER:FACTOR, e.g. 45:0.7 (member 45 is
    /// the root longeron under the shakers and sensors; bay s's eight members start at
    /// 45 + 8 s, corner c's longeron at 45 + 8 s + 2 c, its face diagonal after it; members
    /// 0-44 are the stations' battens and diagonals); repeat the flag for several
    #[arg(long, value_name = "MEMBER:FACTOR")]
    pub damage: Vec<String>,
    /// Random seed of the commanded inputs and the noise.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Record length in seconds.
    #[arg(long, value_name = "S", default_value_t = 50.0)]
    pub seconds: f64,
    /// What the sensors measure (smd only; the truss has accelerometers).
    #[arg(long, value_enum, default_value_t = Measure::Displacement)]
    pub measure: Measure,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Testbed {
    /// The three-mass spring-mass-damper system of the paper's Section III.
    Smd,
    /// The cantilevered eight-bay truss of the paper's Section IV.
    Truss,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DriftArg {
    /// Follow the drift when the detector can.
    On,
    /// The detectors as identified.
    Off,
}

/// What the tracked frequency scale is fitted to (`--drift-fit`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DriftFitArg {
    /// The detector's choice.
    Auto,
    /// The model's output error (the residuals where the model does not reproduce the
    /// outputs).
    Output,
    /// The full detectors' residual energy.
    Residuals,
}

/// What the outputs of the test bed measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Measure {
    /// Mass displacements (D = 0).
    Displacement,
    /// Mass accelerations (D != 0).
    Acceleration,
}

/// The OKID least-squares solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SolverArg {
    /// Cholesky of the Gram matrix; when it is near-singular, the spectral solve on noisy
    /// records and the orthogonal one on clean records.
    Auto,
    /// Cholesky of the Gram matrix (an error if it is singular).
    Cholesky,
    /// Eigendecomposition of the Gram matrix, directions below its rounding level dropped.
    Spectral,
    /// Householder QR of the data matrix, then an SVD of its triangular factor (slowest,
    /// most accurate on clean rank-deficient data).
    Orthogonal,
}

#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// Healthy records (data CSV, or MAT v5 by the .mat extension); several records are
    /// fitted together, each from its own start.
    #[arg(value_name = "DATA.csv", required = true)]
    pub data: Vec<PathBuf>,
    /// Input (actuator force) channels, comma-separated.
    #[arg(long, value_name = "NAMES", value_delimiter = ',', required = true)]
    pub inputs: Vec<String>,
    /// Output (sensor) channels, comma-separated.
    #[arg(long, value_name = "NAMES", value_delimiter = ',', required = true)]
    pub outputs: Vec<String>,
    /// Model order n; default: the smallest order of a stabilization sweep (up to half the
    /// Hankel matrix's smaller side, at most 400) that holds 90% of the most consistent modes
    /// of any swept order.
    #[arg(long, value_name = "N")]
    pub order: Option<usize>,
    /// Observer order l (OKID); default: N / (10 (r + q)), at most 1000, at least n / q.
    #[arg(long, value_name = "L")]
    pub observer_order: Option<usize>,
    /// Hankel block rows; default: l (raised to hold the order).
    #[arg(long, value_name = "A")]
    pub alpha: Option<usize>,
    /// Hankel block columns; default: l (raised to hold the order).
    #[arg(long, value_name = "B")]
    pub beta: Option<usize>,
    /// Realize with ERA/DC (data correlations over XI block lags) instead of plain ERA.
    #[arg(long, value_name = "XI")]
    pub era_dc: Option<usize>,
    /// Each record starts with the structure at rest and unforced: fit every sample, with zero
    /// history, instead of leaving the first L as history (wrong if it was already moving).
    #[arg(long)]
    pub from_rest: bool,
    /// The least-squares solve of OKID (docs/method.md).
    #[arg(long, value_enum, default_value = "auto", value_name = "SOLVER")]
    pub solver: SolverArg,
    /// Sample time in seconds, for data without a time column.
    #[arg(long, value_name = "S")]
    pub dt: Option<f64>,
    /// For MAT files holding one matrix: the names of its columns (or rows), comma-separated.
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub columns: Option<Vec<String>>,
    /// Refuse an unstable identified model (an error, no file) instead of warning.
    #[arg(long)]
    pub strict: bool,
    /// Repair spikes before identifying (each replaced by the mean of its neighbours). They
    /// are always looked for and reported: a sample that jumps away from its neighbours and
    /// back, its second difference beyond 10 robust standard deviations of the record's
    /// around it
    #[arg(long)]
    pub repair_spikes: bool,
    /// Identify from the records as they are. By default each record's channel means are
    /// removed first (offsets of sensors and load cells are no response of the structure) and
    /// kept in the model file as its "operating_point"
    #[arg(long)]
    pub keep_offsets: bool,
    /// Low-pass (zero phase, at 80% of the new Nyquist frequency) and decimate the records to
    /// this rate before identifying, e.g. 50 on 200 Hz data: the model's sample time follows.
    /// For structures whose modes lie far below the sample rate's Nyquist frequency
    #[arg(long, value_name = "HZ")]
    pub resample: Option<f64>,
    /// Look for the physical modes at the records' rate only. By default, when the outputs
    /// hold 99.9% of their energy in a lower band, the modes there come from a second sweep
    /// on the records decimated to it (the model is realized at the records' rate either way)
    #[arg(long)]
    pub single_band: bool,
    /// The stabilization diagram's highest frequency (default: 1.5 times the highest physical
    /// mode's, at most the Nyquist frequency)
    #[arg(long, value_name = "HZ")]
    pub fmax: Option<f64>,
    /// Also plot the Hankel singular values and a stabilization diagram (.png or .svg).
    #[arg(long, value_name = "PLOT.png")]
    pub plot: Option<PathBuf>,
    /// Model file to write.
    #[arg(long, value_name = "MODEL.json")]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub struct DesignArgs {
    /// Healthy records (data CSV, or MAT v5 by the .mat extension). With two or more, the
    /// last is held out for scoring and calibration and the others identify the model; with
    /// one, its last --holdout fraction is held out.
    #[arg(value_name = "HEALTHY.csv", required = true)]
    pub data: Vec<PathBuf>,
    /// Input (actuator force) channels, comma-separated.
    #[arg(long, value_name = "NAMES", value_delimiter = ',', required = true)]
    pub inputs: Vec<String>,
    /// Output (sensor) channels, comma-separated.
    #[arg(long, value_name = "NAMES", value_delimiter = ',', required = true)]
    pub outputs: Vec<String>,
    /// Detector file to write (calibrated, with the chosen settings under "design").
    #[arg(long, value_name = "DETECTOR.json")]
    pub out: PathBuf,
    /// Also write the chosen model (model file).
    #[arg(long, value_name = "MODEL.json")]
    pub model_out: Option<PathBuf>,
    /// Target false alarms per hour of monitoring.
    #[arg(long, value_name = "R", default_value_t = monitoring::alarm::CalibrationParams::default().false_alarm_rate)]
    pub false_alarm_rate: f64,
    /// Window of the RMS statistic, samples (the alarm hold is the same).
    #[arg(long, value_name = "W", default_value_t = monitoring::alarm::CalibrationParams::default().window)]
    pub window: usize,
    /// Observer orders to try, comma-separated; default: a ladder halving down from
    /// N / (10 (r + q)) (at most 1000), five rungs.
    #[arg(long, value_name = "L,L,...", value_delimiter = ',')]
    pub observer_orders: Option<Vec<usize>>,
    /// Model orders to try, comma-separated; default: 2 to 16, then about 25% apart up to
    /// --max-order; the best is refined between its neighbours.
    #[arg(long, value_name = "N,N,...", value_delimiter = ',')]
    pub orders: Option<Vec<usize>>,
    /// The largest model order tried by default.
    #[arg(long, value_name = "N", default_value_t = design::DesignParams::default().max_order)]
    pub max_order: usize,
    /// Refuse when the best worst-actuator contrast is below this (off by default: the
    /// refusal is on the time to detect a total failure, --max-detection-time).
    #[arg(long, value_name = "C", default_value_t = design::DesignParams::default().min_contrast)]
    pub min_contrast: f64,
    /// Refuse when a total failure of some actuator would take longer than this to detect,
    /// at the calibrated false-alarm rate (seconds; default: 20 periods of the identified
    /// structure's first mode, at least 1 s). Also the longest delivered-fraction window:
    /// past 1 s, windows of 2, 5, 10 s ... up to it are calibrated while the shorter cannot
    /// see half a command lost.
    #[arg(long, value_name = "S")]
    pub max_detection_time: Option<f64>,
    /// Fraction of a single record held out for scoring and calibration.
    #[arg(long, value_name = "F", default_value_t = design::DesignParams::default().holdout)]
    pub holdout: f64,
    /// Which detection equations: displacement (Eq. 20, D = 0) or acceleration (Eq. 28);
    /// auto picks from D.
    #[arg(long, value_enum, default_value_t = VariantArg::Auto)]
    pub variant: VariantArg,
    /// Width of every candidate's Eq. 9 cut-off, as `fdi synthesize --taper` (4 smooths the
    /// drift tracking's detectors on band-limited records; see method.md); 1 is the hard cut.
    #[arg(long, value_name = "W", default_value_t = 1.0)]
    pub taper: f64,
    /// Each record starts with the structure at rest and unforced (see `fdi identify`).
    #[arg(long)]
    pub from_rest: bool,
    /// The rate to identify and detect at: `off` for the records' rate; a rate in Hz that
    /// divides the records' (zero-phase low-pass at 80% of the new Nyquist frequency, then
    /// decimation); `auto` the largest power of two that keeps 99.9% of every output's
    /// energy, as identify's low band. The detector then decimates the records it monitors
    #[arg(long, value_name = "HZ|auto|off", default_value = "off")]
    pub resample: String,
    /// Repair the spikes found before the search (see `fdi identify --repair-spikes`)
    #[arg(long)]
    pub repair_spikes: bool,
    /// Outputs the inputs explain poorly (a coherence below 0.8 times the best-explained
    /// output's share of energy) carry excitation nobody measured: `try`
    /// searches again without the weakest one, two and three and keeps the set with the most
    /// outputs within 5% of the best score; `keep` uses every output given
    #[arg(long, value_enum, default_value_t = WeakOutputsArg::Try)]
    pub weak_outputs: WeakOutputsArg,
    /// Design on the records as they are. By default each record is identified and scored
    /// with its channel means removed, and the detector removes the means of all the records
    /// from whatever it monitors (its "operating_point")
    #[arg(long)]
    pub keep_offsets: bool,
    /// Sensor banks for the chosen detector, as `fdi synthesize` builds them (with at least
    /// one more output than inputs, so that `monitor` tells a failed sensor from a failed
    /// actuator); `off` builds the full detectors only.
    #[arg(long, value_enum, default_value_t = SensorBanks::Auto)]
    pub sensor_banks: SensorBanks,
    /// Sample time in seconds, for data without a time column.
    #[arg(long, value_name = "S")]
    pub dt: Option<f64>,
    /// For MAT files holding one matrix: the names of its columns (or rows), comma-separated.
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub columns: Option<Vec<String>>,
    /// Also plot the score of every candidate against its model order, one line per observer
    /// order (.png or .svg).
    #[arg(long, value_name = "DESIGN.png")]
    pub plot: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct SynthesizeArgs {
    /// Model file (JSON with dt, inputs, outputs, a, b, c, d).
    #[arg(value_name = "MODEL.json")]
    pub model: PathBuf,
    /// Horizon p; default: the smallest that satisfies the existence condition.
    #[arg(long, value_name = "P")]
    pub horizon: Option<usize>,
    /// Which detection equations: displacement (Eq. 20, D = 0) or acceleration (Eq. 28);
    /// auto picks from D.
    #[arg(long, value_enum, default_value_t = VariantArg::Auto)]
    pub variant: VariantArg,
    /// Relative singular-value cut-off of the minimum-norm solve of Eq. 9.
    #[arg(long, value_name = "TOL", default_value_t = imatrix::SynthesisParams::default().rel_tol)]
    pub rel_tol: f64,
    /// Width of that cut-off: singular values from TOL/W to TOL*W (of the largest) are inverted
    /// with a weight rising smoothly from 0 to 1, kept in the detector, whose drift tracking
    /// synthesizes with it (4 smooths that family on band-limited records; see method.md);
    /// 1 is the paper's hard cut.
    #[arg(long, value_name = "W", default_value_t = 1.0)]
    pub taper: f64,
    /// Detector file to write.
    #[arg(long, value_name = "DETECTOR.json")]
    pub out: PathBuf,
    /// Healthy records (data CSV) to calibrate alarm thresholds on; the detector then
    /// carries them (records other than the one the model was identified from).
    #[arg(long, value_name = "HEALTHY.csv", num_args = 1..)]
    pub calibrate: Vec<PathBuf>,
    /// Target false alarms per hour of monitoring, for the calibration.
    #[arg(long, value_name = "R", default_value_t = monitoring::alarm::CalibrationParams::default().false_alarm_rate, requires = "calibrate")]
    pub false_alarm_rate: f64,
    /// Window of the RMS statistic, samples (the alarm hold is the same).
    #[arg(long, value_name = "W", default_value_t = monitoring::alarm::CalibrationParams::default().window, requires = "calibrate")]
    pub window: usize,
    /// Sample time in seconds, for calibration records without a time column.
    #[arg(long, value_name = "S", requires = "calibrate")]
    pub dt: Option<f64>,
    /// Refuse when an actuator's contrast on the calibration records (its signature's RMS
    /// over its residual's: what a total failure would show) is below this.
    #[arg(long, value_name = "C", default_value_t = imatrix::check::MIN_CONTRAST, requires = "calibrate")]
    pub min_contrast: f64,
    /// Sensor banks: with at least one more output than inputs, also build the detectors of
    /// the model without each sensor, so that `monitor` tells a failed sensor from a failed
    /// actuator (method.md section 8); `off` builds the full detectors only.
    #[arg(long, value_enum, default_value_t = SensorBanks::Auto)]
    pub sensor_banks: SensorBanks,
    /// Monitor records as they are. By default the detector removes an operating point from
    /// them: the calibration records' channel means, or without them the model file's
    #[arg(long)]
    pub keep_offsets: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VariantArg {
    /// Acceleration when D is numerically nonzero, displacement otherwise.
    Auto,
    /// Eq. 9-22 (D = 0).
    Displacement,
    /// Eq. 25-28 (D != 0).
    Acceleration,
}

impl VariantArg {
    /// The variant asked for, `None` for auto.
    pub fn variant(self) -> Option<imatrix::Variant> {
        match self {
            VariantArg::Auto => None,
            VariantArg::Displacement => Some(imatrix::Variant::Displacement),
            VariantArg::Acceleration => Some(imatrix::Variant::Acceleration),
        }
    }
}

#[derive(Debug, Args)]
pub struct MonitorArgs {
    /// Detector file written by `fdi synthesize`.
    #[arg(value_name = "DETECTOR.json")]
    pub detector: PathBuf,
    /// Data CSV (or MAT v5, by the .mat extension) with the detector's output and input
    /// channels (`-` with --stream: standard input).
    #[arg(value_name = "DATA.csv")]
    pub data: PathBuf,
    /// More data CSVs, monitored one after the other with the same detector (needs
    /// --out-dir).
    #[arg(value_name = "MORE.csv")]
    pub more: Vec<PathBuf>,
    /// Residuals CSV to write (columns t and one per actuator); required unless --stream or
    /// --out-dir.
    #[arg(
        long,
        value_name = "RESIDUALS.csv",
        required_unless_present_any = ["stream", "out_dir"]
    )]
    pub out: Option<PathBuf>,
    /// Monitor each data CSV given (DATA.csv and MORE.csv) and write, per record named STEM,
    /// DIR/STEM.csv (its residuals) and, with a calibrated detector, DIR/STEM.events.json
    /// (its alarms). The drift tracking's syntheses are kept from one record to the next:
    /// each record's numbers are those of monitoring it alone, in less time.
    #[arg(
        long,
        value_name = "DIR",
        conflicts_with_all = ["out", "events", "delivered", "stream", "plot", "truth", "structure", "columns"]
    )]
    pub out_dir: Option<PathBuf>,
    /// For a MAT file holding one matrix: the names of its columns (or rows), comma-separated.
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub columns: Option<Vec<String>>,
    /// Alarms (JSON) to write; needs a detector calibrated with `synthesize --calibrate`.
    #[arg(long, value_name = "EVENTS.json")]
    pub events: Option<PathBuf>,
    /// Delivered-fraction CSV to write (detectors calibrated by this fdi): per actuator the
    /// fraction of its command it delivers, over the longest window ending at each sample,
    /// with its 95% interval (`t,<input>,<input>_lo,<input>_hi,...`).
    #[arg(long, value_name = "DELIVERED.csv")]
    pub delivered: Option<PathBuf>,
    /// Real-time mode: read CSV rows as they arrive (a header first), write each residual row
    /// and each alarm change (a `# alarm ...` line) to standard output at once.
    #[arg(long, conflicts_with_all = ["out", "plot", "truth", "delivered"])]
    pub stream: bool,
    /// Sample time in seconds, for data without a time column.
    #[arg(long, value_name = "S")]
    pub dt: Option<f64>,
    /// Also plot the residuals, one panel per actuator (.png or .svg).
    #[arg(long, value_name = "PLOT.png")]
    pub plot: Option<PathBuf>,
    /// Known fault intervals (the JSON of `fdi simulate --truth-out`): report each actuator's
    /// residual while failed against its level while healthy, and shade them in the plot.
    #[arg(long, value_name = "TRUTH.json")]
    pub truth: Option<PathBuf>,
    /// Follow the structure's drift (method.md section 9): estimate the frequency scale
    /// from the data and run the detectors synthesized at it, with a structure alarm when it
    /// leaves the healthy range (kind drift) or when every shaker's residual lights with
    /// nothing its signature explains (kind change: a local change such as damage, never a
    /// shaker alarm; each shaker alarm is then decided a longest delivered-fraction window,
    /// 1 s or more for a slow structure, after it came on); the first 4 s (at least 400
    /// samples) find the scale, and their alarms are decided once the search ends, at the
    /// scale it found (the events' structure.decided_from says when). Needs a detector with
    /// a drift model and a calibration (`fdi synthesize --calibrate` and `fdi design` write
    /// both); `off` monitors with the detectors as identified
    #[arg(long, value_enum, default_value_t = DriftArg::On)]
    pub drift: DriftArg,
    /// Largest drift followed: frequency scales within 1 +- R
    #[arg(long, value_name = "R", default_value_t = 0.05)]
    pub drift_range: f64,
    /// What the tracked frequency scale is fitted to: `auto` the detector's choice (its
    /// calibration tracked the healthy records both ways), `output` the model's output
    /// error where the model, simulated from rest, reproduces the record's outputs (else
    /// the residuals), `residuals` the full detectors' residual energy. The events file's
    /// structure.fit says which one a record was tracked on
    #[arg(long, value_enum, value_name = "FIT", default_value_t = DriftFitArg::Auto)]
    pub drift_fit: DriftFitArg,
    /// Write the tracked frequency scale as CSV: t, frequency_scale, ci_low, ci_high (one
    /// row per update, every 0.5 s)
    #[arg(long, value_name = "SCALE.csv")]
    pub structure: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// `truss`: simulate healthy and faulty records of the eight-bay truss, identify a
    /// 160-state model from the healthy one for sensor set A, synthesize, monitor the faulty
    /// one (the paper's Section IV, Fig. 5). `smd`: the Section III system from its exact
    /// model (Fig. 2).
    #[arg(long, value_enum, default_value_t = Testbed::Truss)]
    pub testbed: Testbed,
    /// Folder for the demo's files (records, model, detector, residuals); none are written
    /// without it.
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
    /// Random seed.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("fdi").chain(args.iter().copied()))
    }

    #[test]
    fn verify_the_command_definition() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }

    #[test]
    fn simulate_flags() {
        let cli = parse(&[
            "simulate",
            "smd",
            "--out",
            "d.csv",
            "--model-out",
            "m.json",
            "--faulty",
            "--noise",
            "0.01",
            "--seed",
            "7",
        ])
        .unwrap();
        let Command::Simulate(a) = cli.command else {
            panic!()
        };
        assert!(a.faulty && a.noise == Some(0.01) && a.seed == 7);
        let cli = parse(&[
            "simulate",
            "truss",
            "--out",
            "d.csv",
            "--truth-out",
            "t.json",
            "--force-noise",
            "0.02",
        ])
        .unwrap();
        let Command::Simulate(a) = cli.command else {
            panic!()
        };
        assert!(matches!(a.testbed, Testbed::Truss) && a.force_noise == Some(0.02));
        assert_eq!(a.truth_out.unwrap(), PathBuf::from("t.json"));
        assert!(parse(&["simulate", "smd"]).is_err(), "--out is required");
        assert!(parse(&["simulate", "beam", "--out", "d.csv"]).is_err());
    }

    #[test]
    fn identify_flags() {
        let cli = parse(&[
            "identify",
            "a.csv",
            "b.csv",
            "--inputs",
            "u1,u2",
            "--outputs",
            "a1,a4",
            "--order",
            "6",
            "--observer-order",
            "40",
            "--out",
            "m.json",
        ])
        .unwrap();
        let Command::Identify(a) = cli.command else {
            panic!()
        };
        assert_eq!(a.data.len(), 2);
        assert_eq!(a.inputs, vec!["u1", "u2"]);
        assert_eq!(a.outputs, vec!["a1", "a4"]);
        assert_eq!((a.order, a.observer_order), (Some(6), Some(40)));
        assert!(
            parse(&[
                "identify",
                "--inputs",
                "u",
                "--outputs",
                "y",
                "--out",
                "m.json"
            ])
            .is_err(),
            "a record is required"
        );
        assert!(
            parse(&["identify", "a.csv", "--outputs", "y", "--out", "m.json"]).is_err(),
            "--inputs is required"
        );
    }

    #[test]
    fn synthesize_flags() {
        let cli = parse(&[
            "synthesize",
            "m.json",
            "--horizon",
            "6",
            "--variant",
            "acceleration",
            "--out",
            "d.json",
        ])
        .unwrap();
        let Command::Synthesize(a) = cli.command else {
            panic!()
        };
        assert_eq!(a.horizon, Some(6));
        assert_eq!(a.variant, VariantArg::Acceleration);
        assert!(parse(&[
            "synthesize",
            "m.json",
            "--variant",
            "velocity",
            "--out",
            "d.json"
        ])
        .is_err());
        assert!(parse(&["synthesize", "m.json", "--horizon", "-1", "--out", "d.json"]).is_err());
    }

    #[test]
    fn monitor_and_demo_flags() {
        let cli = parse(&[
            "monitor", "d.json", "x.csv", "--out", "r.csv", "--dt", "0.001",
        ])
        .unwrap();
        let Command::Monitor(a) = cli.command else {
            panic!()
        };
        assert_eq!(a.dt, Some(0.001));
        let cli = parse(&["demo", "--out-dir", "o"]).unwrap();
        let Command::Demo(a) = cli.command else {
            panic!()
        };
        assert_eq!(a.out_dir.unwrap(), PathBuf::from("o"));
    }

    #[test]
    fn stream_events_and_calibration_flags() {
        let cli = parse(&["monitor", "d.json", "-", "--stream", "--events", "e.json"]).unwrap();
        let Command::Monitor(a) = cli.command else {
            panic!()
        };
        assert!(a.stream && a.out.is_none() && a.events.is_some());
        assert!(
            parse(&["monitor", "d.json", "x.csv"]).is_err(),
            "--out or --stream"
        );
        assert!(parse(&["monitor", "d.json", "-", "--stream", "--out", "r.csv"]).is_err());
        let cli = parse(&[
            "synthesize",
            "m.json",
            "--out",
            "d.json",
            "--calibrate",
            "h1.csv",
            "h2.csv",
            "--false-alarm-rate",
            "1",
        ])
        .unwrap();
        let Command::Synthesize(a) = cli.command else {
            panic!()
        };
        assert_eq!(a.calibrate.len(), 2);
        assert_eq!(a.false_alarm_rate, 1.0);
        assert!(
            parse(&["synthesize", "m.json", "--out", "d.json", "--window", "8"]).is_err(),
            "--window needs --calibrate"
        );
    }

    #[test]
    fn global_quiet_and_verbose() {
        let cli = parse(&[
            "-v", "-v", "monitor", "d.json", "x.csv", "--out", "r.csv", "--quiet",
        ])
        .unwrap();
        assert!(cli.quiet);
        assert_eq!(cli.verbose, 2);
    }
}

/// `--weak-outputs`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum WeakOutputsArg {
    /// Try the outputs without the weak ones too.
    Try,
    /// Every output given.
    Keep,
}

/// `--sensor-banks`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SensorBanks {
    /// Build them when there are at least r + 1 outputs.
    Auto,
    /// Do not build them.
    Off,
}
