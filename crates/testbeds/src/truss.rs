//! The cantilevered eight-bay NASA truss of the paper's Section IV (method.md section 7), as a
//! 3-D finite-element model.
//!
//! # Geometry and topology
//! `x` runs along the truss from the wall (`x = 0`) to the free end (`x = 4 m`), `y` is
//! horizontal across it and `z` vertical. Nine stations `s = 0..8` at `x = 0.5 s` each hold the
//! four corners `(y, z) in {0, 0.5}^2` of a 0.5 m square: 36 node balls, of which the four of
//! station 0 are clamped to the wall and carry no degrees of freedom, leaving **32 free
//! nodes**. The **109 struts** are pin-jointed bars:
//!
//! | kind | count |
//! |---|---|
//! | longerons (station `s` to `s+1`, each corner) | 4 x 8 = 32 |
//! | battens (the four edges of each station's square, the wall's included) | 4 x 9 = 36 |
//! | face diagonals (one per side face per bay, alternating direction bay to bay) | 4 x 8 = 32 |
//! | cross-section diagonals (one per station) | 9 |
//!
//! The wall station's battens and diagonal join clamped nodes: they are in the count, as in
//! the physical truss, but add no stiffness to the free degrees of freedom.
//!
//! # Struts, masses, supports, damping
//! Aluminium tubes of 0.5 in outer diameter and 0.1 in wall (`A = 8.107e-5 m^2`),
//! `E = 7.03e10 N/m^2`, density 2700 kg/m^3; a bar of length `L` along the unit vector `e`
//! has stiffness `(E A / L) [e e', -e e'; -e e', e e']` and half its mass lumped at each end.
//! Each node ball adds [`NODE_BALL_MASS`] (chosen, see its doc, so that the first two
//! horizontal bending modes come near the paper's 13.1 Hz and 61.3 Hz). The two hangers
//! that stop vertical motion are modelled as rigid vertical supports: the `z` degree of
//! freedom of every free node is removed, leaving 64 degrees of freedom (`x`, `y` of 32
//! nodes). Every mode has [`DAMPING_RATIO`] of critical damping.
//!
//! # Actuators, sensors, sampling
//! Both shakers push horizontally (`y`) on the bottom near-side line of nodes (`y = 0,
//! z = 0`): shaker 1 at the free end (station 8), shaker 2 in the middle (station 4).
//! Accelerometers measure `y` acceleration on the same line at bays 4, 5, 6 and 8 (sensors
//! 1-4), so sensor set A = {1, 4} is collocated with the shakers. The modal model keeps the
//! modes below [`MAX_MODE_HZ`], the 500 Hz Nyquist frequency at 1 ms (the bar model's
//! modes above it are axial and racking modes of the stiff struts; the shaker forces are
//! band-limited to 400 Hz, so those modes respond quasi-statically and add no acceleration),
//! with acceleration output and its `D` term, discretised with a zero-order hold at
//! `dt = 1 ms` mode by mode (exactly).
//!
//! # Records
//! [`simulate`] drives both shakers with independent Gaussian white noise through a
//! 4th-order Butterworth low-pass ([`SimOptions::band_hz`], default 400 Hz, so that the
//! excitation covers the modelled band), adds accelerometer noise and force-transducer noise
//! (each 1% of the channel's RMS by default), and switches shakers off over fault
//! intervals: the structure then receives no force, while the record keeps the measured
//! command.

use crate::faults::{applied_inputs, FaultInterval};
use crate::signals;
use faer::Mat;
use lti::StateSpace;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;
use std::f64::consts::PI;

/// Bay length, m.
pub const BAY: f64 = 0.5;
/// Number of bays.
pub const BAYS: usize = 8;
/// Young's modulus of the struts, N/m^2.
pub const YOUNG: f64 = 7.03e10;
/// Strut tube outer diameter, m (0.5 in).
pub const OUTER_DIAMETER: f64 = 0.0127;
/// Strut tube wall thickness, m (0.1 in).
pub const WALL: f64 = 0.00254;
/// Density of aluminium, kg/m^3.
pub const DENSITY: f64 = 2700.0;
/// Mass of one node ball (with its share of bolts and fittings), kg.
///
/// Chosen so that the first horizontal bending mode comes at the paper's 13.1 Hz: the
/// frequencies scale about as `1 / sqrt(total mass)`; with 1 kg balls the first two
/// horizontal bending modes are 11.40 and 53.77 Hz, and 0.67 kg gives **13.100 Hz and
/// 61.64 Hz** (paper: 13.1 and 61.3 Hz, +0.6%). Their ratio, 4.71, is set by the geometry
/// (shear flexibility of the single-diagonal bays), not by the masses; the paper's is 4.68.
pub const NODE_BALL_MASS: f64 = 0.67;
/// Modal damping ratio of every mode.
pub const DAMPING_RATIO: f64 = 0.01;
/// Modes above this frequency (the Nyquist frequency) are left out of the state-space
/// model, Hz.
pub const MAX_MODE_HZ: f64 = 500.0;
/// Sample time, s.
pub const DT: f64 = 1e-3;
/// Station of each accelerometer (sensors 1-4 at bays 4, 5, 6, 8).
pub const SENSOR_STATIONS: [usize; 4] = [4, 5, 6, 8];
/// Station of each shaker (shaker 1 at the free end, shaker 2 in the middle).
pub const SHAKER_STATIONS: [usize; 2] = [8, 4];

/// Sensor sets of the paper's Table 1, as 0-based sensor indices.
pub fn sensor_set(name: char) -> Option<[usize; 2]> {
    match name.to_ascii_uppercase() {
        'A' => Some([0, 3]),
        'B' => Some([1, 2]),
        'C' => Some([1, 3]),
        _ => None,
    }
}

/// Kind of strut.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum StrutKind {
    /// Along `x`, between stations.
    Longeron,
    /// An edge of a station's square.
    Batten,
    /// A diagonal of a side face of a bay.
    FaceDiagonal,
    /// The diagonal of a station's square.
    SectionDiagonal,
}

/// The truss geometry: node coordinates and struts.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// Node coordinates, index `4 s + c` for station `s`, corner `c`.
    pub nodes: Vec<[f64; 3]>,
    /// Struts as node pairs with their kind.
    pub struts: Vec<(usize, usize, StrutKind)>,
}

/// Corner `c` of a station: `(y, z)`.
const CORNERS: [(f64, f64); 4] = [(0.0, 0.0), (BAY, 0.0), (BAY, BAY), (0.0, BAY)];

/// Node index of station `s`, corner `c`.
pub fn node(s: usize, c: usize) -> usize {
    4 * s + c
}

/// The geometry of the eight-bay truss.
pub fn geometry() -> Geometry {
    let mut nodes = Vec::new();
    for s in 0..=BAYS {
        for (y, z) in CORNERS {
            nodes.push([BAY * s as f64, y, z]);
        }
    }
    let mut struts = Vec::new();
    for s in 0..=BAYS {
        for c in 0..4 {
            struts.push((node(s, c), node(s, (c + 1) % 4), StrutKind::Batten));
        }
        let (a, b) = if s % 2 == 0 { (0, 2) } else { (1, 3) };
        struts.push((node(s, a), node(s, b), StrutKind::SectionDiagonal));
    }
    for s in 0..BAYS {
        for c in 0..4 {
            struts.push((node(s, c), node(s + 1, c), StrutKind::Longeron));
            // Face c joins corners c and c+1; alternate the diagonal's direction.
            let (from, to) = if s % 2 == 0 {
                (c, (c + 1) % 4)
            } else {
                ((c + 1) % 4, c)
            };
            struts.push((node(s, from), node(s + 1, to), StrutKind::FaceDiagonal));
        }
    }
    Geometry { nodes, struts }
}

/// Cross-section area of a strut, m^2.
pub fn strut_area() -> f64 {
    let inner = OUTER_DIAMETER - 2.0 * WALL;
    PI / 4.0 * (OUTER_DIAMETER * OUTER_DIAMETER - inner * inner)
}

/// The finite-element model on the free degrees of freedom.
#[derive(Debug, Clone)]
pub struct FeModel {
    /// Stiffness matrix (`dofs x dofs`), N/m.
    pub stiffness: Mat<f64>,
    /// Lumped mass of each degree of freedom, kg.
    pub mass: Vec<f64>,
    /// For each degree of freedom, `(node, direction)` with direction 0 = x, 1 = y.
    pub dofs: Vec<(usize, usize)>,
    /// Natural frequencies, Hz, ascending.
    pub frequencies: Vec<f64>,
    /// Mass-normalised mode shapes (`dofs x modes`), same order.
    pub shapes: Mat<f64>,
}

impl FeModel {
    /// Degree of freedom of `node` in direction `dir`, if it is free.
    pub fn dof(&self, node: usize, dir: usize) -> Option<usize> {
        self.dofs.iter().position(|&d| d == (node, dir))
    }
}

/// The first member index of bay `s`'s struts in [`geometry`]'s list: the stations' 45
/// struts come first (station `t`'s four battens then its section diagonal at `5 t ..
/// 5 t + 4`), then bay `s` (from station `s` to `s + 1`, `s = 0..7`) holds eight, corner by
/// corner: the longeron of corner `c` at `45 + 8 s + 2 c`, the face diagonal after it. Member
/// 45 is the root longeron of the bottom near-side corner (under the shakers and sensors).
pub fn bay_members(s: usize) -> usize {
    5 * (BAYS + 1) + 8 * s
}

/// A change of the structure against the one identified (method.md section 9): every
/// stiffness scaled by `frequency_scale^2` (every natural frequency by `frequency_scale`,
/// mode shapes and damping ratios kept: the first-order effect of temperature), and members
/// that lost stiffness (damage, which moves some modes and not others).
#[derive(Debug, Clone, PartialEq)]
pub struct Structure {
    /// Every natural frequency's factor (1 = as built).
    pub frequency_scale: f64,
    /// `(member, factor)`: member (an index into [`geometry`]'s struts, see
    /// [`bay_members`]) at `factor` of its axial stiffness.
    pub damage: Vec<(usize, f64)>,
}

impl Default for Structure {
    fn default() -> Self {
        Self {
            frequency_scale: 1.0,
            damage: Vec::new(),
        }
    }
}

impl Structure {
    /// Whether this is the structure as built.
    pub fn is_nominal(&self) -> bool {
        self.frequency_scale == 1.0 && self.damage.is_empty()
    }

    /// Checks the values: a scale in 0.5..=2, members that exist, factors in (0, 1].
    pub fn check(&self) -> Result<(), String> {
        let s = self.frequency_scale;
        if !(s.is_finite() && (0.5..=2.0).contains(&s)) {
            return Err(format!("frequency scale {s} must be between 0.5 and 2"));
        }
        let members = geometry().struts.len();
        for &(m, f) in &self.damage {
            if m >= members {
                return Err(format!(
                    "member {m} does not exist: the truss has members 0..{}",
                    members - 1
                ));
            }
            if !(f.is_finite() && f > 0.0 && f <= 1.0) {
                return Err(format!(
                    "member {m}'s stiffness factor {f} must be in (0, 1] (1 = undamaged)"
                ));
            }
        }
        Ok(())
    }

    /// Parses a damage `MEMBER:FACTOR`, e.g. `45:0.7`.
    pub fn parse_damage(text: &str) -> Result<(usize, f64), String> {
        let (m, f) = text
            .split_once(':')
            .ok_or_else(|| format!("{text:?}: expected MEMBER:FACTOR, e.g. 45:0.7"))?;
        let m = m
            .trim()
            .parse::<usize>()
            .map_err(|_| format!("{text:?}: member {m:?} is not a member number"))?;
        let f = f
            .trim()
            .parse::<f64>()
            .map_err(|_| format!("{text:?}: factor {f:?} is not a number"))?;
        Ok((m, f))
    }
}

/// Assembles and solves the finite-element model as built.
pub fn fe_model() -> FeModel {
    fe_model_of(&Structure::default())
}

/// Assembles and solves the finite-element model of a changed structure (values checked by
/// [`Structure::check`]; others are a programming error and panic).
pub fn fe_model_of(structure: &Structure) -> FeModel {
    if let Err(e) = structure.check() {
        panic!("fe_model_of: {e}");
    }
    let stiffness_factor = |m: usize| {
        structure.frequency_scale.powi(2)
            * structure
                .damage
                .iter()
                .filter(|&&(d, _)| d == m)
                .map(|&(_, f)| f)
                .product::<f64>()
    };
    let geo = geometry();
    let area = strut_area();
    // Free DOFs: x and y of nodes of stations 1..8 (z is held by the hangers).
    let dofs: Vec<(usize, usize)> = (4..geo.nodes.len())
        .flat_map(|n| [(n, 0), (n, 1)])
        .collect();
    let index = |n: usize, d: usize| -> Option<usize> {
        if n < 4 || d == 2 {
            None
        } else {
            Some(2 * (n - 4) + d)
        }
    };
    let nd = dofs.len();
    let mut k = Mat::<f64>::zeros(nd, nd);
    let mut node_mass = vec![NODE_BALL_MASS; geo.nodes.len()];
    for (member, &(a, b, _)) in geo.struts.iter().enumerate() {
        let (pa, pb) = (geo.nodes[a], geo.nodes[b]);
        let d = [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let e = [d[0] / len, d[1] / len, d[2] / len];
        let ka = stiffness_factor(member) * YOUNG * area / len;
        let m = DENSITY * area * len;
        node_mass[a] += m / 2.0;
        node_mass[b] += m / 2.0;
        for i in 0..3 {
            for j in 0..3 {
                let v = ka * e[i] * e[j];
                for (na, nb, sign) in [(a, a, 1.0), (b, b, 1.0), (a, b, -1.0), (b, a, -1.0)] {
                    if let (Some(p), Some(q)) = (index(na, i), index(nb, j)) {
                        k[(p, q)] += sign * v;
                    }
                }
            }
        }
    }
    let mass: Vec<f64> = dofs.iter().map(|&(n, _)| node_mass[n]).collect();
    // K phi = w^2 M phi with M diagonal: S = M^-1/2 K M^-1/2 is symmetric.
    let s = Mat::from_fn(nd, nd, |i, j| k[(i, j)] / (mass[i] * mass[j]).sqrt());
    // The stiffness of a clamped, pin-jointed, triangulated truss is finite: the
    // symmetric eigensolver converges.
    let evd = s
        .self_adjoint_eigen(faer::Side::Lower)
        .expect("symmetric eigendecomposition of the truss");
    let frequencies: Vec<f64> = (0..nd)
        .map(|i| evd.S()[i].max(0.0).sqrt() / (2.0 * PI))
        .collect();
    let u = evd.U();
    let shapes = Mat::from_fn(nd, nd, |i, j| u[(i, j)] / mass[i].sqrt());
    FeModel {
        stiffness: k,
        mass,
        dofs,
        frequencies,
        shapes,
    }
}

/// A mode of the finite-element model, for reports.
#[derive(Debug, Clone, Serialize)]
pub struct FeMode {
    /// Natural frequency, Hz.
    pub frequency_hz: f64,
    /// Damping ratio.
    pub damping_ratio: f64,
    /// Fraction of the mode's kinetic energy in `y` motion, 0..1.
    pub horizontal_fraction: f64,
    /// True for a horizontal bending mode: mostly `y` motion with all four nodes of each
    /// station moving together.
    pub horizontal_bending: bool,
}

/// The modes of the FE model with their classification.
pub fn fe_modes(fe: &FeModel) -> Vec<FeMode> {
    (0..fe.frequencies.len())
        .map(|m| {
            let (mut ey, mut et) = (0.0, 0.0);
            for (i, &(_, dir)) in fe.dofs.iter().enumerate() {
                let e = fe.mass[i] * fe.shapes[(i, m)].powi(2);
                et += e;
                if dir == 1 {
                    ey += e;
                }
            }
            // Rigid-section check: the y motion of the four corners of each station agree.
            let mut spread = 0.0;
            let mut level = 0.0;
            for s in 1..=BAYS {
                let ys: Vec<f64> = (0..4)
                    .filter_map(|c| fe.dof(node(s, c), 1))
                    .map(|d| fe.shapes[(d, m)])
                    .collect();
                let mean = ys.iter().sum::<f64>() / ys.len() as f64;
                spread += ys.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
                level += ys.iter().map(|v| v * v).sum::<f64>();
            }
            let horizontal_fraction = if et > 0.0 { ey / et } else { 0.0 };
            FeMode {
                frequency_hz: fe.frequencies[m],
                damping_ratio: DAMPING_RATIO,
                horizontal_fraction,
                horizontal_bending: horizontal_fraction > 0.8 && spread < 0.05 * level,
            }
        })
        .collect()
}

/// Frequencies of the first `count` horizontal bending modes, Hz.
pub fn bending_frequencies(fe: &FeModel, count: usize) -> Vec<f64> {
    fe_modes(fe)
        .iter()
        .filter(|m| m.horizontal_bending)
        .take(count)
        .map(|m| m.frequency_hz)
        .collect()
}

/// The discrete state-space model: inputs `u1` (shaker 1), `u2` (shaker 2), outputs the
/// `y` accelerations of the chosen sensors (0-based indices into sensors 1-4), named
/// `a1..a4` after their sensor numbers.
pub fn model(fe: &FeModel, sensors: &[usize]) -> StateSpace {
    let keep: Vec<usize> = (0..fe.frequencies.len())
        .filter(|&m| fe.frequencies[m] > 0.0 && fe.frequencies[m] <= MAX_MODE_HZ)
        .collect();
    let nm = keep.len();
    let (r, q) = (SHAKER_STATIONS.len(), sensors.len());
    let shaker_dof: Vec<usize> = SHAKER_STATIONS
        .iter()
        .map(|&s| fe.dof(node(s, 0), 1).expect("shaker node is free"))
        .collect();
    let sensor_dof: Vec<usize> = sensors
        .iter()
        .map(|&k| {
            fe.dof(node(SENSOR_STATIONS[k], 0), 1)
                .expect("sensor node is free")
        })
        .collect();
    let mut a = Mat::<f64>::zeros(2 * nm, 2 * nm);
    let mut b = Mat::<f64>::zeros(2 * nm, r);
    let mut c = Mat::<f64>::zeros(q, 2 * nm);
    let mut d = Mat::<f64>::zeros(q, r);
    for (slot, &m) in keep.iter().enumerate() {
        let w = 2.0 * PI * fe.frequencies[m];
        let z = DAMPING_RATIO;
        // eta'' + 2 z w eta' + w^2 eta = phi_a' F; acceleration = phi_s eta''.
        let ac = Mat::from_fn(2, 2, |i, j| match (i, j) {
            (0, 1) => 1.0,
            (1, 0) => -w * w,
            (1, 1) => -2.0 * z * w,
            _ => 0.0,
        });
        let bc = Mat::from_fn(2, r, |i, j| {
            if i == 1 {
                fe.shapes[(shaker_dof[j], m)]
            } else {
                0.0
            }
        });
        let cc = Mat::from_fn(q, 2, |i, j| {
            let ps = fe.shapes[(sensor_dof[i], m)];
            if j == 0 {
                -w * w * ps
            } else {
                -2.0 * z * w * ps
            }
        });
        let dm = Mat::from_fn(q, r, |i, j| {
            fe.shapes[(sensor_dof[i], m)] * fe.shapes[(shaker_dof[j], m)]
        });
        let names = |p: &str, k: usize| (1..=k).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
        let sys = lti::zoh::discretize(&ac, &bc, &cc, &dm, DT, names("u", r), names("y", q))
            .expect("finite modal model");
        let o = 2 * slot;
        a.submatrix_mut(o, o, 2, 2).copy_from(sys.a());
        b.submatrix_mut(o, 0, 2, r).copy_from(sys.b());
        c.submatrix_mut(0, o, q, 2).copy_from(sys.c());
        for i in 0..q {
            for j in 0..r {
                d[(i, j)] += dm[(i, j)];
            }
        }
    }
    let inputs = (1..=r).map(|i| format!("u{i}")).collect();
    let outputs = sensors.iter().map(|k| format!("a{}", k + 1)).collect();
    StateSpace::new(a, b, c, d, DT, inputs, outputs).expect("finite truss model")
}

/// Settings of a simulated truss record.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Length in seconds.
    pub seconds: f64,
    /// Shaker force standard deviation before band-limiting, N.
    pub force_std: f64,
    /// Band limit of the shaker forces, Hz (4th-order Butterworth low-pass).
    pub band_hz: f64,
    /// Accelerometer noise, fraction of each channel's RMS.
    pub sensor_noise: f64,
    /// Force-transducer noise, fraction of each force's RMS.
    pub force_noise: f64,
    /// Shaker-off intervals.
    pub faults: Vec<FaultInterval>,
    /// Sensor faults (applied to the readings, after the sensor noise).
    pub sensor_faults: Vec<crate::sensors::SensorFault>,
    /// The structure (as built by default).
    pub structure: Structure,
    /// Random seed.
    pub seed: u64,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            seconds: 50.0,
            force_std: 1.0,
            band_hz: 400.0,
            sensor_noise: 0.01,
            force_noise: 0.01,
            faults: Vec::new(),
            sensor_faults: Vec::new(),
            structure: Structure::default(),
            seed: 1,
        }
    }
}

/// A band limit checked against the Nyquist frequency; the error names the setting `name`.
pub fn check_band(name: &str, band_hz: f64) -> Result<f64, String> {
    if !(band_hz > 0.0 && band_hz < 0.5 / DT) {
        return Err(format!(
            "{name} {band_hz} Hz must be between 0 and the Nyquist frequency, {} Hz",
            0.5 / DT
        ));
    }
    Ok(band_hz)
}

/// The paper's failure test: shaker 1 off for 20-40 s, shaker 2 off for 10-15 s and 30-40 s.
pub fn paper_faults() -> Vec<FaultInterval> {
    vec![
        FaultInterval::off(0, 20.0, 40.0),
        FaultInterval::off(1, 10.0, 15.0),
        FaultInterval::off(1, 30.0, 40.0),
    ]
}

/// A simulated truss record: all four accelerometers, both force transducers.
#[derive(Debug, Clone)]
pub struct SimRecord {
    /// Times, s.
    pub t: Vec<f64>,
    /// Measured commanded forces (force-transducer readings of the command), `u1, u2`.
    pub forces: Vec<Vec<f64>>,
    /// Forces the structure received.
    pub applied: Vec<Vec<f64>>,
    /// Accelerations `a1..a4`, with sensor noise.
    pub accelerations: Vec<Vec<f64>>,
}

impl SimRecord {
    /// The measured forces and the accelerations of `sensors` (0-based), as channel slices:
    /// `(inputs, outputs)`, what identification, design and monitoring take.
    pub fn channels(&self, sensors: &[usize]) -> (Vec<&[f64]>, Vec<&[f64]>) {
        (
            self.forces.iter().map(Vec::as_slice).collect(),
            sensors
                .iter()
                .map(|&k| self.accelerations[k].as_slice())
                .collect(),
        )
    }
}

/// Second-order Butterworth low-pass section (bilinear transform), applied in place.
fn butterworth2(x: &mut [f64], cutoff_hz: f64, dt: f64) {
    let k = (PI * cutoff_hz * dt).tan();
    let norm = 1.0 / (1.0 + std::f64::consts::SQRT_2 * k + k * k);
    let b0 = k * k * norm;
    let (b1, b2) = (2.0 * b0, b0);
    let a1 = 2.0 * (k * k - 1.0) * norm;
    let a2 = (1.0 - std::f64::consts::SQRT_2 * k + k * k) * norm;
    let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
    for v in x.iter_mut() {
        let y = b0 * *v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
        x2 = x1;
        x1 = *v;
        y2 = y1;
        y1 = y;
        *v = y;
    }
}

/// Simulates the truss (all four sensors) from rest.
pub fn simulate(opts: &SimOptions) -> SimRecord {
    let fe = fe_model_of(&opts.structure);
    let sys = model(&fe, &[0, 1, 2, 3]);
    // Lengths from users are checked by `crate::record_length` first; here a bad one is
    // a programming error.
    let len = crate::record_length(opts.seconds, DT)
        .unwrap_or_else(|e| panic!("SimOptions::seconds: {e}"));
    let mut rng = signals::rng(opts.seed);
    let mut commanded = signals::white_noise(&mut rng, 2, len, opts.force_std);
    for f in &mut commanded {
        // Fourth order: two second-order sections.
        butterworth2(f, opts.band_hz, DT);
        butterworth2(f, opts.band_hz, DT);
    }
    let applied = applied_inputs(&commanded, &opts.faults, 0.0, DT);
    let refs: Vec<&[f64]> = applied.iter().map(Vec::as_slice).collect();
    let mut accelerations = sys.simulate(&refs, None);
    signals::add_relative_noise(&mut rng, &mut accelerations, opts.sensor_noise);
    if !opts.sensor_faults.is_empty() {
        // A dead sensor reads its noise: the noise level of each channel.
        let noise: Vec<f64> = accelerations
            .iter()
            .map(|a| opts.sensor_noise * signals::rms(a))
            .collect();
        crate::sensors::apply(
            &mut accelerations,
            &opts.sensor_faults,
            0.0,
            DT,
            &noise,
            opts.seed,
        );
    }
    let mut forces = commanded;
    for f in &mut forces {
        let std = opts.force_noise * signals::rms(f);
        for v in f.iter_mut() {
            let e: f64 = StandardNormal.sample(&mut rng);
            *v += std * e;
        }
    }
    SimRecord {
        t: signals::sample_times(len, DT),
        forces,
        applied,
        accelerations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stiffness_and_mass_are_symmetric_positive_definite() {
        let fe = fe_model();
        let k = &fe.stiffness;
        assert_eq!(k.nrows(), 64, "x and y of 32 free nodes");
        let scale = (0..64).map(|i| k[(i, i)]).fold(0.0, f64::max);
        for i in 0..64 {
            for j in 0..64 {
                assert!((k[(i, j)] - k[(j, i)]).abs() <= 1e-12 * scale);
            }
        }
        assert!(
            k.llt(faer::Side::Lower).is_ok(),
            "K is positive definite (the truss is clamped and triangulated)"
        );
        assert!(fe.mass.iter().all(|&m| m > NODE_BALL_MASS));
        // The clamped wall nodes (station 0) carry no degree of freedom.
        assert!(fe.dofs.iter().all(|&(n, _)| n >= 4));
        assert!(
            fe.dofs.iter().all(|&(_, d)| d < 2),
            "z is held by the hangers"
        );
        // Mass-normalised shapes: phi' M phi = I.
        for m in 0..5 {
            let g: f64 = (0..64)
                .map(|i| fe.mass[i] * fe.shapes[(i, m)].powi(2))
                .sum();
            assert!((g - 1.0).abs() < 1e-10);
        }
    }

    #[test]
    fn first_two_bending_modes_near_the_paper() {
        let fe = fe_model();
        let f = bending_frequencies(&fe, 2);
        assert!((f[0] - 13.1).abs() < 0.05 * 13.1, "{f:?}");
        assert!((f[1] - 61.3).abs() < 0.05 * 61.3, "{f:?}");
    }

    #[test]
    fn first_mode_against_a_cantilever_beam_estimate() {
        // Euler-Bernoulli cantilever: the four longerons at +-0.25 m from the neutral axis
        // give I = 4 A 0.25^2; the mass per length is the truss's free mass over 4 m.
        // f1 = (1.875^2 / 2 pi) sqrt(EI / (mu L^4)). Shear flexibility of the bays, which a
        // beam ignores, can only lower the truss's frequency: the FE value must lie within
        // 20% below the estimate. Shear also lowers the second mode much more than the
        // first, so f2 / f1 lies between 3 and the beam's 6.27.
        let fe = fe_model();
        let ei = YOUNG * 4.0 * strut_area() * 0.25f64.powi(2);
        let len = BAY * BAYS as f64;
        let mu = fe.mass.iter().sum::<f64>() / 2.0 / len;
        let beam = 1.875f64.powi(2) / (2.0 * PI) * (ei / (mu * len.powi(4))).sqrt();
        let f = bending_frequencies(&fe, 2);
        assert!(
            f[0] < beam && f[0] > 0.8 * beam,
            "FE {} Hz, beam {beam} Hz",
            f[0]
        );
        assert!(
            f[1] / f[0] > 3.0 && f[1] / f[0] < 6.27,
            "ratio {}",
            f[1] / f[0]
        );
    }

    #[test]
    fn modal_model_is_stable_with_collocated_direct_terms() {
        let fe = fe_model();
        let sys = model(&fe, &[0, 3]);
        assert_eq!((sys.r(), sys.q()), (2, 2));
        assert_eq!(sys.outputs(), &["a1".to_string(), "a4".to_string()]);
        assert!(sys.spectral_radius() < 1.0);
        // Sensor 4 sits on shaker 1 and sensor 1 on shaker 2: D is dominated by those terms.
        let d = sys.d();
        assert!(
            d[(1, 0)] > 5.0 * d[(0, 0)].abs() && d[(0, 1)] > 5.0 * d[(1, 1)].abs(),
            "{d:?}"
        );
    }

    #[test]
    fn topology_has_the_papers_counts() {
        let g = geometry();
        assert_eq!(g.nodes.len() - 4, 32, "free nodes");
        assert_eq!(g.struts.len(), 109);
        let count = |k| g.struts.iter().filter(|s| s.2 == k).count();
        assert_eq!(count(StrutKind::Longeron), 32);
        assert_eq!(count(StrutKind::Batten), 36);
        assert_eq!(count(StrutKind::FaceDiagonal), 32);
        assert_eq!(count(StrutKind::SectionDiagonal), 9);
        // No strut is doubled.
        for (i, a) in g.struts.iter().enumerate() {
            for b in &g.struts[..i] {
                assert!(!((a.0 == b.0 && a.1 == b.1) || (a.0 == b.1 && a.1 == b.0)));
            }
        }
        assert!((strut_area() - 8.107e-5).abs() < 1e-8);
    }

    #[test]
    fn a_frequency_scale_moves_every_mode_and_keeps_the_shapes() {
        let base = fe_model();
        for scale in [0.98, 1.005] {
            let moved = fe_model_of(&Structure {
                frequency_scale: scale,
                ..Default::default()
            });
            for (m, (a, b)) in base.frequencies.iter().zip(&moved.frequencies).enumerate() {
                assert!(
                    (b - scale * a).abs() < 1e-9 * a.max(1.0),
                    "mode {m}: {b} vs {a}"
                );
            }
            let (a, b) = (base.shapes.col(0), moved.shapes.col(0));
            let dot: f64 = (0..a.nrows()).map(|i| a[i] * b[i] * base.mass[i]).sum();
            assert!((dot.abs() - 1.0).abs() < 1e-9, "first shape changed: {dot}");
        }
    }

    #[test]
    fn a_damaged_root_longeron_moves_some_modes_and_not_others() {
        let member = bay_members(0);
        assert_eq!(geometry().struts[member].2, StrutKind::Longeron);
        assert_eq!(geometry().struts[member].0, node(0, 0));
        let base = bending_frequencies(&fe_model(), 4);
        let damaged = bending_frequencies(
            &fe_model_of(&Structure {
                frequency_scale: 1.0,
                damage: vec![(member, 0.7)],
            }),
            4,
        );
        let change: Vec<f64> = base
            .iter()
            .zip(&damaged)
            .map(|(a, b)| b / a - 1.0)
            .collect();
        // The first bending mode strains the root most: it drops; the changes differ.
        assert!(change[0] < -0.003, "{change:?}");
        assert!(change.iter().all(|c| *c <= 1e-12), "{change:?}");
        let spread = change.iter().fold(0.0f64, |m, c| m.max(c.abs()))
            - change.iter().fold(1.0f64, |m, c| m.min(c.abs()));
        assert!(spread > 0.002, "not one scale for all: {change:?}");
        assert!(Structure::parse_damage("45:0.7") == Ok((45, 0.7)));
        assert!(Structure {
            frequency_scale: 1.0,
            damage: vec![(999, 0.5)]
        }
        .check()
        .is_err());
    }
}
