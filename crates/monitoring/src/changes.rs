//! What the monitor decides, as values: actuator alarms and their changes of state, sensor
//! alarms and theirs. Every stage of the decision pipeline speaks these.

use serde::{Deserialize, Serialize};

/// One alarm: `start` and `end` in seconds (`end` is `None` while it is still on), `peak` the
/// largest windowed RMS during it; with a delivered-fraction calibration, the estimate over
/// its interval ([`crate::delivered`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Alarm {
    /// Start time, s.
    pub start: f64,
    /// End time, s, or `None` for an alarm still on.
    pub end: Option<f64>,
    /// Largest windowed RMS during the alarm (residual units).
    pub peak: f64,
    /// The delivered fraction over the alarm's interval (1: all of the command, 0: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delivered: Option<f64>,
    /// Its 95% interval.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delivered_ci: Option<[f64; 2]>,
    /// `R^2`: the fraction of the residual's energy over the interval that the signature
    /// explains (near 1 for a gain fault, near 0 for a stuck, offset or oscillating one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub explained: Option<f64>,
    /// What kind of fault the estimate says it is ([`FaultKind::of`]), with one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<FaultKind>,
    /// With the estimate: the actuator's command over the interval against the calibration
    /// records', as the RMS of its signature over its largest in one (longest) window of
    /// theirs: above 1, stronger than anything the healthy records had. From
    /// [`EXCITATION_NOTE`], the structure is driven harder than the detector learnt from,
    /// and the alarm may be the structure's response rather than the actuator.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub excitation: Option<f64>,
}

/// The excitation that reached the structure (an alarm's [`Alarm::excitation`] times the
/// magnitude of its delivered fraction) from which the command line notes it: twice the
/// strongest window of the healthy records. The excitation itself is the command's, which
/// a fault inflates (half the command delivered doubles it against the structure's motion:
/// 1.6 on the Meloland overpass with its record doubled over 20 s, 0.85 delivered); a
/// healthy record of that bridge with every channel four times as large, whose residual
/// (the model's error) is four times as large too, gave alarms at 2.8 and 2.3 (delivered
/// about 1), and the 2009 and 2010 earthquakes, which soften it by 10-15%, at 6.6 and 9.8.
pub const EXCITATION_NOTE: f64 = 2.0;

/// What an actuator alarm's delivered-fraction estimate says the fault is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FaultKind {
    /// The actuator delivers a fraction of its command (`delivered >= -0.25`): the
    /// signature explains the residual (`explained >= 0.8`), or what it leaves is at the
    /// healthy level (within [`GAIN_MISFIT`] times the healthy misfit's RMS).
    Gain,
    /// It delivers the command reversed (`delivered < -0.25`, explained as for a gain).
    Reversed,
    /// Something other than the command, or besides it: a command the actuator no longer
    /// follows, an oscillation, a stuck or drifting actuator.
    Other,
}

/// The smallest command over an alarm, as its [`Alarm::excitation`] (the RMS of its
/// signature over the healthy records' strongest window), for which the delivered fraction
/// says what kind of fault it is. Below it the estimate `sum e s / sum s^2` divides by
/// nearly nothing: the Meloland overpass's record with its input set to zero over 20 s, the
/// bridge still shaking, gave alarms at 3.5e-5 times the healthy command, "delivered"
/// 413,085 and -230,287 with the signature (the offsets' trace) explaining 94-95% of the
/// residual. A response with no command behind it is a fault of kind
/// [`FaultKind::Other`] (the actuator acting on its own, or another source), whatever the
/// estimate.
pub const EXCITATION_FLOOR: f64 = 0.01;

/// Whether an [`Alarm::excitation`] (or a window's) is below [`EXCITATION_FLOOR`]: no
/// command to take a fraction of.
pub fn no_command(excitation: f64) -> bool {
    excitation < EXCITATION_FLOOR
}

/// The share of the residual's energy the signature must explain for a gain fault.
pub const GAIN_EXPLAINED: f64 = 0.8;

/// The largest RMS of what the signature leaves of the residual over an alarm, over the
/// healthy records' misfit, for a gain fault whose signature explains less than
/// [`GAIN_EXPLAINED`]. A real structure's healthy residual is a good part of a partial
/// loss's: on a bridge (Meloland, its embankment's record doubled over 20 s, so 50%
/// delivered) the signature explained 76% of the residual and left 1.8 times the healthy
/// misfit's RMS, in the strong shaking where the healthy residual itself is larger; a
/// command replaced by an unrelated signal leaves several times the healthy level.
pub const GAIN_MISFIT: f64 = 2.0;

impl FaultKind {
    /// Its name in the events file: `gain`, `reversed` or `other`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Gain => "gain",
            Self::Reversed => "reversed",
            Self::Other => "other",
        }
    }

    /// The kind of a fault with this delivered fraction and explained energy.
    pub fn of(delivered: f64, explained: f64) -> Self {
        Self::of_misfit(delivered, explained, None)
    }

    /// The kind of a fault with this delivered fraction, explained energy, misfit (the RMS
    /// of what the signature leaves over the healthy misfit's, where measured) and
    /// excitation ([`Alarm::excitation`], where measured): [`FaultKind::Other`] below
    /// [`EXCITATION_FLOOR`], else [`FaultKind::of_misfit`].
    pub fn of_estimate(
        delivered: f64,
        explained: f64,
        misfit: Option<f64>,
        excitation: Option<f64>,
    ) -> Self {
        if excitation.is_some_and(no_command) {
            Self::Other
        } else {
            Self::of_misfit(delivered, explained, misfit)
        }
    }

    /// The kind of a fault with this delivered fraction, explained energy and misfit (the
    /// RMS of what the signature leaves over the healthy misfit's, where measured).
    pub fn of_misfit(delivered: f64, explained: f64, misfit: Option<f64>) -> Self {
        let explains = explained >= GAIN_EXPLAINED;
        let healthy_rest = misfit.is_some_and(|m| m <= GAIN_MISFIT);
        if explained.is_nan() || !(explains || healthy_rest) {
            Self::Other
        } else if delivered < -0.25 {
            Self::Reversed
        } else {
            Self::Gain
        }
    }
}

impl Alarm {
    /// An alarm with no delivered-fraction estimate.
    pub fn new(start: f64, end: Option<f64>, peak: f64) -> Self {
        Self {
            start,
            end,
            peak,
            delivered: None,
            delivered_ci: None,
            explained: None,
            kind: None,
            excitation: None,
        }
    }
}

/// A change of an actuator's alarm state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AlarmChange {
    /// The alarm of `actuator` came on at `t` with statistic `level`.
    On {
        /// Actuator index.
        actuator: usize,
        /// Time, s.
        t: f64,
        /// Windowed RMS.
        level: f64,
    },
    /// The alarm of `actuator` ended (see [`Alarm`]).
    Off {
        /// Actuator index.
        actuator: usize,
        /// The finished alarm.
        alarm: Alarm,
    },
}

/// One sensor alarm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorAlarm {
    /// Start, s.
    pub start: f64,
    /// End, s (`None` while on).
    pub end: Option<f64>,
    /// Largest windowed RMS over threshold among the detectors that use the sensor.
    pub peak: f64,
    /// What the evidence says: `stuck`, `dead`, `gain` or `other`.
    pub kind: String,
    /// With `gain`: the sensor's level over the alarm relative to before, against the other
    /// sensors' (1: unchanged).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gain: Option<f64>,
}

/// A change of a sensor's alarm state.
#[derive(Debug, Clone, PartialEq)]
pub enum SensorChange {
    /// Sensor `sensor`'s alarm came on at `t` (its start may be earlier).
    On {
        /// 0-based output.
        sensor: usize,
        /// Time of the decision, s.
        t: f64,
        /// The alarm's start, s.
        start: f64,
        /// Whether it is a dropout (no value), which is known at once; the kind of the
        /// others is known at their end.
        dropout: bool,
    },
    /// Its alarm ended.
    Off {
        /// 0-based output.
        sensor: usize,
        /// The finished alarm.
        alarm: SensorAlarm,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kind_of_a_fault() {
        assert_eq!(FaultKind::of(0.5, 0.99), FaultKind::Gain);
        assert_eq!(FaultKind::of(0.0, 0.95), FaultKind::Gain);
        assert_eq!(FaultKind::of(-1.0, 0.95), FaultKind::Reversed);
        assert_eq!(FaultKind::of(0.1, 0.4), FaultKind::Other);
        assert_eq!(FaultKind::of(-1.0, f64::NAN), FaultKind::Other);
        // What the signature leaves at the healthy level: a gain, whatever it explains.
        assert_eq!(FaultKind::of_misfit(0.5, 0.7, Some(1.8)), FaultKind::Gain);
        assert_eq!(
            FaultKind::of_misfit(-1.0, 0.5, Some(1.2)),
            FaultKind::Reversed
        );
        assert_eq!(FaultKind::of_misfit(0.5, 0.7, Some(2.5)), FaultKind::Other);
        assert_eq!(FaultKind::of_misfit(0.5, 0.7, None), FaultKind::Other);
        assert_eq!(FaultKind::of_misfit(0.5, 0.9, Some(5.0)), FaultKind::Gain);
        // No command over the alarm: whatever the estimate says, not a share of it.
        assert_eq!(
            FaultKind::of_estimate(4e5, 0.95, Some(1.0), Some(3.5e-5)),
            FaultKind::Other
        );
        assert_eq!(
            FaultKind::of_estimate(-2e5, 0.94, Some(1.0), Some(0.5 * EXCITATION_FLOOR)),
            FaultKind::Other
        );
        assert_eq!(
            FaultKind::of_estimate(0.5, 0.95, Some(1.0), Some(EXCITATION_FLOOR)),
            FaultKind::Gain
        );
        assert_eq!(
            FaultKind::of_estimate(-1.0, 0.95, None, None),
            FaultKind::Reversed
        );
        let json = serde_json::to_string(&FaultKind::Reversed).unwrap();
        assert_eq!(json, "\"reversed\"");
    }
}
