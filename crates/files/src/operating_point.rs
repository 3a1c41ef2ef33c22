//! The operating point ([`lti::offsets::OperatingPoint`]) as the model file and the detector
//! file keep it:
//!
//! ```json
//! "operating_point": {"inputs": [0.0], "outputs": [0.12, -0.03],
//!                     "input_rms": [1.0], "output_rms": [0.5, 0.4]}
//! ```
//!
//! One entry per channel, in the file's `inputs` and `outputs` order: each channel's mean
//! over the healthy records, and its RMS about the mean.

use lti::offsets::OperatingPoint;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

#[derive(Serialize, Deserialize)]
struct Raw {
    inputs: Vec<f64>,
    outputs: Vec<f64>,
    input_rms: Vec<f64>,
    output_rms: Vec<f64>,
}

impl From<&OperatingPoint> for Raw {
    fn from(op: &OperatingPoint) -> Self {
        Self {
            inputs: op.inputs.clone(),
            outputs: op.outputs.clone(),
            input_rms: op.input_rms.clone(),
            output_rms: op.output_rms.clone(),
        }
    }
}

impl From<Raw> for OperatingPoint {
    fn from(raw: Raw) -> Self {
        Self {
            inputs: raw.inputs,
            outputs: raw.outputs,
            input_rms: raw.input_rms,
            output_rms: raw.output_rms,
        }
    }
}

/// The JSON value of an operating point.
pub fn to_value(op: &OperatingPoint) -> serde_json::Value {
    serde_json::to_value(Raw::from(op)).unwrap_or_default()
}

/// An operating point from its JSON value; `None` when it is not of that shape.
pub fn from_value(v: &serde_json::Value) -> Option<OperatingPoint> {
    serde_json::from_value::<Raw>(v.clone())
        .ok()
        .map(Into::into)
}

/// `#[serde(with = "files::operating_point::optional")]` for an `Option<OperatingPoint>`
/// field.
pub mod optional {
    use super::*;

    /// Writes the operating point (or nothing: skip it with `skip_serializing_if`).
    pub fn serialize<S: Serializer>(op: &Option<OperatingPoint>, s: S) -> Result<S::Ok, S::Error> {
        op.as_ref().map(Raw::from).serialize(s)
    }

    /// Reads it.
    pub fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Option<OperatingPoint>, D::Error> {
        Ok(Option::<Raw>::deserialize(d)?.map(Into::into))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_through_json() {
        let op = OperatingPoint {
            inputs: vec![0.5],
            outputs: vec![1.0, -2.0],
            input_rms: vec![3.0],
            output_rms: vec![0.25, 4.0],
        };
        assert_eq!(from_value(&to_value(&op)), Some(op));
        assert_eq!(from_value(&serde_json::json!({"inputs": [1.0]})), None);
    }
}
