//! Each output's coherence with the inputs under the outputs' names, as the model and
//! detector files keep it ([`lti::coherence`]).

use lti::IoRecord;
use serde::{Deserialize, Serialize};

/// One output's coherence with the inputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelCoherence {
    /// The output's name.
    pub output: String,
    /// The share of its energy about its mean the inputs explain, 0..1
    /// ([`lti::coherence::Coherence::explained`]).
    pub explained: f64,
    /// Whether it does not vary at all in any record (no energy to explain: a dead,
    /// disconnected or stuck sensor), which its share of 0 does not tell from a channel
    /// the inputs do not explain. Written only when true; absent in older files.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub silent: bool,
}

/// Each output's coherence with the inputs over `records` at the default settings, under
/// the names `outputs` (empty when the records are too short to tell).
pub fn of(records: &[IoRecord<'_>], outputs: &[String]) -> Vec<ChannelCoherence> {
    lti::coherence::coherence(records, &lti::coherence::CoherenceParams::default())
        .map(|c| {
            outputs
                .iter()
                .zip(c.explained)
                .enumerate()
                .map(|(j, (name, explained))| ChannelCoherence {
                    output: name.clone(),
                    explained,
                    silent: lti::constant_value(
                        records.iter().filter_map(|rec| rec.outputs.get(j).copied()),
                    )
                    .is_some(),
                })
                .collect()
        })
        .unwrap_or_default()
}
