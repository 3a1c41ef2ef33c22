//! A test bed's record, as both front ends simulate it (`fdi simulate`, `fdi.simulate`): the
//! paper's Section III system (`smd`) or the eight-bay truss of Section IV, with faults, sensor
//! faults and noise.

use lti::StateSpace;
use testbeds::faults::FaultInterval;
use testbeds::sensors::SensorFault;
use testbeds::{smd, truss};
use thiserror::Error;

/// Which test bed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Testbed {
    /// The Section III three-mass system (three actuators, one sensor per mass, `dt = 0.1 s`).
    Smd,
    /// The eight-bay truss (two shakers, four accelerometers, 1 kHz).
    Truss,
}

impl Testbed {
    /// Its sample time, s.
    pub fn dt(self) -> f64 {
        match self {
            Testbed::Smd => smd::DT,
            Testbed::Truss => truss::DT,
        }
    }

    /// Its input (actuator) names, in order: what faults name.
    pub fn inputs(self) -> Vec<String> {
        match self {
            Testbed::Smd => smd::model(smd::Output::Displacement).inputs().to_vec(),
            Testbed::Truss => vec!["u1".into(), "u2".into()],
        }
    }

    /// Its output (sensor) names, in order: what sensor faults name.
    pub fn outputs(self) -> Vec<String> {
        match self {
            Testbed::Smd => smd::model(smd::Output::Displacement).outputs().to_vec(),
            Testbed::Truss => (1..=4).map(|i| format!("a{i}")).collect(),
        }
    }
}

/// What a scenario sets that its test bed does not have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Setting {
    /// Noise on the measured forces.
    ForceNoise,
    /// The band of the forces.
    Band,
    /// Sensor faults.
    SensorFaults,
    /// Acceleration output in place of displacement.
    Measure,
    /// A changed structure (frequency scale, damaged members).
    Structure,
}

/// Settings of [`simulate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The test bed.
    pub testbed: Testbed,
    /// Record length, s. Default 50.
    pub seconds: f64,
    /// Sensor noise, a fraction of each output's RMS; `None`: the test bed's default (1% for
    /// the truss, none for `smd`).
    pub noise: Option<f64>,
    /// Force-transducer noise (truss), a fraction of each force's RMS; `None`: 1%.
    pub force_noise: Option<f64>,
    /// Band of the forces (truss), Hz; `None`: the test bed's default.
    pub band_hz: Option<f64>,
    /// The paper's failure profile (Fig. 2 for `smd`, Section IV for the truss).
    pub paper_faults: bool,
    /// Further intervals where an actuator delivers a fraction of its command.
    pub faults: Vec<FaultInterval>,
    /// Sensor faults (truss).
    pub sensor_faults: Vec<SensorFault>,
    /// Acceleration output for `smd` (displacement by default).
    pub acceleration: bool,
    /// The truss's structure: its frequency scale and damaged members (as built by default).
    pub structure: truss::Structure,
    /// Seed of the excitation and the noise.
    pub seed: u64,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            testbed: Testbed::Truss,
            seconds: 50.0,
            noise: None,
            force_noise: None,
            band_hz: None,
            paper_faults: false,
            faults: Vec::new(),
            sensor_faults: Vec::new(),
            acceleration: false,
            structure: truss::Structure::default(),
            seed: 1,
        }
    }
}

/// A simulated record and its truth.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// Time stamps, s.
    pub t: Vec<f64>,
    /// Commanded inputs (forces), one vector per input.
    pub inputs: Vec<Vec<f64>>,
    /// Measured outputs, one vector per output.
    pub outputs: Vec<Vec<f64>>,
    /// The exact model (the truss's with all four accelerometers).
    pub model: StateSpace,
    /// Every actuator fault applied (the paper's profile and those given).
    pub faults: Vec<FaultInterval>,
    /// Every sensor fault applied.
    pub sensor_faults: Vec<SensorFault>,
    /// The truss's finite-element modes (none for `smd`).
    pub fe_modes: Vec<truss::FeMode>,
    /// For a changed structure, what changed (the truth file's `structure`).
    pub structure: Option<StructureTruth>,
}

/// What changed in a simulated structure, for the truth file.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StructureTruth {
    /// Every natural frequency's factor.
    pub frequency_scale: f64,
    /// The damaged members and their stiffness factors.
    pub damage: Vec<MemberDamage>,
    /// The horizontal bending modes below 200 Hz, as built and as simulated.
    pub bending_modes: Vec<ModeChange>,
}

/// One damaged member.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MemberDamage {
    /// Its index (see `testbeds::truss::bay_members`).
    pub member: usize,
    /// Its stiffness factor.
    pub factor: f64,
}

/// One mode's frequency as built and as simulated.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModeChange {
    /// As built, Hz.
    pub nominal_hz: f64,
    /// As simulated, Hz.
    pub frequency_hz: f64,
    /// `frequency_hz / nominal_hz - 1`.
    pub change: f64,
}

/// Why a scenario cannot be simulated.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The record length is not usable.
    #[error("record length: {0}")]
    Seconds(String),
    /// A noise level is out of range.
    #[error("{message}")]
    Noise {
        /// Force-transducer noise (else sensor noise).
        force: bool,
        /// What is wrong.
        message: String,
    },
    /// The band is out of range.
    #[error("{0}")]
    Band(String),
    /// A structure change out of range.
    #[error("{0}")]
    Structure(String),
    /// A setting the test bed does not have.
    #[error("{}", not_here(*.testbed, *.setting))]
    NotForTestbed {
        /// The test bed.
        testbed: Testbed,
        /// The setting.
        setting: Setting,
    },
}

fn not_here(testbed: Testbed, setting: Setting) -> String {
    match (testbed, setting) {
        (Testbed::Smd, Setting::SensorFaults) => "sensor faults apply to the truss only: the Section III system has one sensor per actuator (q = r), too few to tell a sensor fault from an actuator fault".into(),
        (Testbed::Smd, Setting::Structure) => "damaged members apply to the truss only (the Section III system takes --frequency-scale)".into(),
        (Testbed::Truss, Setting::Measure) => "acceleration output applies to the Section III system only: the truss has accelerometers".into(),
        (_, Setting::ForceNoise) => "force noise applies to the truss only (the Section III system's commands are its forces)".into(),
        (_, Setting::Band) => "the force band applies to the truss only (the Section III system is driven by its Fig. 2 inputs)".into(),
        (_, s) => format!("{s:?} does not apply to this test bed"),
    }
}

/// Simulates the scenario: the record, the exact model and the truth.
pub fn simulate(s: &Scenario) -> Result<Simulated, ScenarioError> {
    testbeds::record_length(s.seconds, s.testbed.dt())
        .map_err(|e| ScenarioError::Seconds(e.to_string()))?;
    let refuse = |setting| {
        Err(ScenarioError::NotForTestbed {
            testbed: s.testbed,
            setting,
        })
    };
    let fraction = |force: bool, v| {
        let name = if force { "force noise" } else { "noise" };
        testbeds::noise_fraction(name, v).map_err(|message| ScenarioError::Noise { force, message })
    };
    match s.testbed {
        Testbed::Smd => {
            if !s.sensor_faults.is_empty() {
                return refuse(Setting::SensorFaults);
            }
            if s.force_noise.is_some() {
                return refuse(Setting::ForceNoise);
            }
            if s.band_hz.is_some() {
                return refuse(Setting::Band);
            }
            if !s.structure.damage.is_empty() {
                return refuse(Setting::Structure);
            }
            s.structure.check().map_err(ScenarioError::Structure)?;
            let output = if s.acceleration {
                smd::Output::Acceleration
            } else {
                smd::Output::Displacement
            };
            let scale = s.structure.frequency_scale;
            let model = smd::model_at(output, scale);
            let mut faults = if s.paper_faults {
                smd::fig2_faults()
            } else {
                Vec::new()
            };
            faults.extend(s.faults.iter().cloned());
            let rec = smd::simulate(
                &model,
                &smd::SimOptions {
                    output,
                    seconds: s.seconds,
                    noise: fraction(false, s.noise.unwrap_or(0.0))?,
                    faults: faults.clone(),
                    seed: s.seed,
                    ..Default::default()
                },
            );
            Ok(Simulated {
                t: rec.t,
                inputs: rec.commanded,
                outputs: rec.outputs,
                model,
                faults,
                sensor_faults: Vec::new(),
                fe_modes: Vec::new(),
                structure: (scale != 1.0).then(|| StructureTruth {
                    frequency_scale: scale,
                    damage: Vec::new(),
                    bending_modes: smd::natural_frequencies(1.0)
                        .iter()
                        .zip(smd::natural_frequencies(scale))
                        .map(|(&a, b)| ModeChange {
                            nominal_hz: a,
                            frequency_hz: b,
                            change: b / a - 1.0,
                        })
                        .collect(),
                }),
            })
        }
        Testbed::Truss => {
            if s.acceleration {
                return refuse(Setting::Measure);
            }
            let mut faults = if s.paper_faults {
                truss::paper_faults()
            } else {
                Vec::new()
            };
            faults.extend(s.faults.iter().cloned());
            s.structure.check().map_err(ScenarioError::Structure)?;
            let defaults = truss::SimOptions::default();
            let opts = truss::SimOptions {
                band_hz: truss::check_band("band", s.band_hz.unwrap_or(defaults.band_hz))
                    .map_err(ScenarioError::Band)?,
                seconds: s.seconds,
                sensor_noise: fraction(false, s.noise.unwrap_or(0.01))?,
                force_noise: fraction(true, s.force_noise.unwrap_or(0.01))?,
                faults: faults.clone(),
                sensor_faults: s.sensor_faults.clone(),
                structure: s.structure.clone(),
                seed: s.seed,
                ..defaults
            };
            let rec = truss::simulate(&opts);
            let fe = truss::fe_model_of(&s.structure);
            let structure = (!s.structure.is_nominal()).then(|| {
                let nominal = truss::bending_frequencies(&truss::fe_model(), 8);
                let now = truss::bending_frequencies(&fe, 8);
                StructureTruth {
                    frequency_scale: s.structure.frequency_scale,
                    damage: s
                        .structure
                        .damage
                        .iter()
                        .map(|&(member, factor)| MemberDamage { member, factor })
                        .collect(),
                    bending_modes: nominal
                        .iter()
                        .zip(&now)
                        .filter(|(a, _)| **a < 200.0)
                        .map(|(&a, &b)| ModeChange {
                            nominal_hz: a,
                            frequency_hz: b,
                            change: b / a - 1.0,
                        })
                        .collect(),
                }
            });
            Ok(Simulated {
                t: rec.t,
                inputs: rec.forces,
                outputs: rec.accelerations,
                model: truss::model(&fe, &[0, 1, 2, 3]),
                faults,
                sensor_faults: s.sensor_faults.clone(),
                fe_modes: truss::fe_modes(&fe),
                structure,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_match_the_models() {
        for tb in [Testbed::Smd, Testbed::Truss] {
            let sim = simulate(&Scenario {
                testbed: tb,
                seconds: 1.0,
                ..Default::default()
            })
            .unwrap();
            assert_eq!(sim.model.inputs(), tb.inputs().as_slice());
            assert_eq!(sim.model.outputs(), tb.outputs().as_slice());
            assert_eq!(sim.inputs.len(), tb.inputs().len());
            assert_eq!(sim.outputs.len(), tb.outputs().len());
            assert_eq!(sim.t.len(), sim.outputs[0].len());
        }
    }

    #[test]
    fn settings_a_test_bed_lacks_are_refused() {
        let smd = |s: Scenario| {
            simulate(&Scenario {
                testbed: Testbed::Smd,
                seconds: 1.0,
                ..s
            })
        };
        for (scenario, setting) in [
            (
                Scenario {
                    force_noise: Some(0.01),
                    ..Default::default()
                },
                Setting::ForceNoise,
            ),
            (
                Scenario {
                    band_hz: Some(10.0),
                    ..Default::default()
                },
                Setting::Band,
            ),
        ] {
            assert_eq!(
                smd(scenario).unwrap_err(),
                ScenarioError::NotForTestbed {
                    testbed: Testbed::Smd,
                    setting
                }
            );
        }
        let err = simulate(&Scenario {
            acceleration: true,
            seconds: 1.0,
            ..Default::default()
        });
        assert!(matches!(
            err,
            Err(ScenarioError::NotForTestbed {
                setting: Setting::Measure,
                ..
            })
        ));
        assert!(matches!(
            simulate(&Scenario {
                seconds: -1.0,
                ..Default::default()
            }),
            Err(ScenarioError::Seconds(_))
        ));
    }
}
