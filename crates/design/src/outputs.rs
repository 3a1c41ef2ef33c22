//! Weak outputs: channels that carry mostly excitation the inputs do not measure, and the
//! output sets [`crate::design`] tries without them.
//!
//! A detection equation hears whatever its outputs carry that the model of the inputs does
//! not predict as a fault. On a real structure some channels respond mostly to excitation
//! nobody measured (a longitudinal sensor under transverse inputs, a floor near the ground,
//! a sensor with its own noise); the channels' coherence with the inputs
//! ([`lti::coherence`]) tells which, without a model. The search then runs on the outputs
//! without the weakest one, two, ... (at most [`MAX_DROPPED`]) besides all of them, and keeps
//! the set with the most outputs whose score is within the tolerance of the best set's: a
//! channel is dropped only when the detectors without it are measurably better.

use serde::Serialize;

pub use files::coherence::ChannelCoherence;

/// Which output sets [`crate::design`] tries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WeakOutputs {
    /// All the outputs, and the sets without the weak ones ([`weak`]).
    #[default]
    Try,
    /// All the outputs only.
    Keep,
}

/// The most weak channels dropped (each drop is one more search).
pub const MAX_DROPPED: usize = 3;

/// The weak outputs, weakest first ([`lti::coherence::weak`]).
pub fn weak(coherence: &[ChannelCoherence]) -> Vec<usize> {
    let shares: Vec<f64> = coherence.iter().map(|c| c.explained).collect();
    lti::coherence::weak(&shares)
}

/// The output sets tried for `q` outputs with `weak` ones (weakest first): all of them, then
/// without the weakest 1, 2, .. (at most [`MAX_DROPPED`]; one output is always kept). Each
/// set lists output indices in their given order.
pub fn sets(q: usize, weak: &[usize]) -> Vec<Vec<usize>> {
    let most = weak.len().min(MAX_DROPPED).min(q.saturating_sub(1));
    (0..=most)
        .map(|d| (0..q).filter(|c| !weak[..d].contains(c)).collect())
        .collect()
}

/// One output set tried and what came of it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OutputSet {
    /// Its outputs.
    pub outputs: Vec<String>,
    /// The best worst-actuator contrast of its search (`None`: no detector).
    pub score: Option<f64>,
    /// Why it gave no detector, if it did not.
    pub failed: Option<String>,
}

/// Which outputs the detector uses, and why.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct OutputChoice {
    /// Every output's coherence with the inputs, in the order given (empty when the records
    /// are too short to tell).
    pub coherence: Vec<ChannelCoherence>,
    /// The outputs found weak, weakest first.
    pub weak: Vec<String>,
    /// The sets tried (the first: every output), with their scores.
    pub tried: Vec<OutputSet>,
    /// Index of the set kept in `tried`.
    pub kept: usize,
    /// Why, in words.
    pub reason: String,
}

impl OutputChoice {
    /// The outputs dropped: those given but not in the set kept.
    pub fn dropped(&self) -> Vec<String> {
        let (Some(all), Some(kept)) = (self.tried.first(), self.tried.get(self.kept)) else {
            return Vec::new();
        };
        let kept = &kept.outputs;
        all.outputs
            .iter()
            .filter(|o| !kept.contains(o))
            .cloned()
            .collect()
    }
}

/// The set to keep of `tried` (the first holds every output): the one with the most outputs
/// whose score is at least `1 - tolerance` times the best; `None` when no set gave a detector.
pub fn choose(tried: &[OutputSet], tolerance: f64) -> Option<usize> {
    let best = tried
        .iter()
        .filter_map(|s| s.score)
        .fold(f64::NEG_INFINITY, f64::max);
    if !best.is_finite() {
        return None;
    }
    (0..tried.len())
        .filter(|&k| {
            tried[k]
                .score
                .is_some_and(|s| s >= best * (1.0 - tolerance))
        })
        .max_by(|&a, &b| {
            tried[a]
                .outputs
                .len()
                .cmp(&tried[b].outputs.len())
                .then(b.cmp(&a))
        })
}

/// The reason for keeping `tried[kept]`, in words.
pub fn reason(coherence: &[ChannelCoherence], tried: &[OutputSet], kept: usize) -> String {
    let of = |name: &str| coherence.iter().find(|c| c.output == name);
    let share = |name: &str| {
        of(name).map_or(String::new(), |c| {
            if c.silent {
                " (does not vary)".into()
            } else {
                format!(" ({:.0}% explained)", 100.0 * c.explained)
            }
        })
    };
    let scored = |s: &OutputSet| match (s.score, &s.failed) {
        (Some(x), _) => format!("{x:.2}"),
        (None, Some(why)) => format!("no detector ({why})"),
        (None, None) => "no detector".into(),
    };
    let others: Vec<String> = tried
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != kept)
        .map(|(_, s)| {
            let without: Vec<&String> = tried[0]
                .outputs
                .iter()
                .filter(|o| !s.outputs.contains(o))
                .collect();
            if without.is_empty() {
                format!("every output: {}", scored(s))
            } else {
                let names: Vec<&str> = without.iter().map(|o| o.as_str()).collect();
                format!("without {}: {}", names.join(", "), scored(s))
            }
        })
        .collect();
    let k = &tried[kept];
    let names: Vec<&String> = tried[0]
        .outputs
        .iter()
        .filter(|o| !k.outputs.contains(o))
        .collect();
    let dropped: Vec<String> = names.iter().map(|o| format!("{o}{}", share(o))).collect();
    let silent = names
        .iter()
        .filter(|o| of(o).is_some_and(|c| c.silent))
        .count();
    let why = match silent {
        0 => "much excitation the inputs do not measure",
        n if n == names.len() => "a sensor that does not vary (dead, disconnected or stuck)",
        _ => "a sensor that does not vary (dead, disconnected or stuck), or much excitation the inputs do not measure",
    };
    let head = if dropped.is_empty() {
        format!("every output kept (worst-actuator contrast {})", scored(k))
    } else {
        format!(
            "{} dropped: {why}; without {} the worst-actuator contrast is {}",
            dropped.join(", "),
            if dropped.len() > 1 { "them" } else { "it" },
            scored(k)
        )
    };
    format!("{head}, against {}", others.join("; "))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coh(v: &[f64]) -> Vec<ChannelCoherence> {
        v.iter()
            .enumerate()
            .map(|(c, &e)| ChannelCoherence {
                output: format!("y{}", c + 1),
                explained: e,
                silent: false,
            })
            .collect()
    }

    fn set(names: &[&str], score: Option<f64>) -> OutputSet {
        OutputSet {
            outputs: names.iter().map(|s| s.to_string()).collect(),
            score,
            failed: score.is_none().then(|| "refused".into()),
        }
    }

    #[test]
    fn the_sets_drop_the_weakest_first_and_keep_one_output() {
        assert_eq!(
            sets(4, &[1, 2]),
            vec![vec![0, 1, 2, 3], vec![0, 2, 3], vec![0, 3]]
        );
        assert_eq!(sets(2, &[1, 0]), vec![vec![0, 1], vec![0]]);
        assert_eq!(sets(3, &[]), vec![vec![0, 1, 2]]);
        assert_eq!(sets(6, &[0, 1, 2, 3, 4]).len(), 1 + MAX_DROPPED);
    }

    #[test]
    fn the_most_outputs_within_the_tolerance_of_the_best_are_kept() {
        let tried = [
            set(&["y1", "y2", "y3"], Some(1.4)),
            set(&["y1", "y3"], Some(5.0)),
            set(&["y3"], Some(5.1)),
        ];
        assert_eq!(choose(&tried, 0.05), Some(1));
        assert_eq!(choose(&tried, 0.0), Some(2));
        let r = reason(&coh(&[0.8, 0.2, 0.9]), &tried, 1);
        assert!(r.starts_with("y2 (20% explained) dropped"), "{r}");
        assert!(
            r.contains("every output: 1.40") && r.contains("without y1, y2: 5.10"),
            "{r}"
        );
        let refused = [set(&["y1", "y2"], None), set(&["y1"], Some(2.0))];
        assert_eq!(choose(&refused, 0.05), Some(1));
        assert_eq!(choose(&[set(&["y1"], None)], 0.05), None);
        let kept = reason(
            &coh(&[0.8, 0.2]),
            &[set(&["y1", "y2"], Some(3.0)), set(&["y1"], Some(2.0))],
            0,
        );
        assert!(
            kept.starts_with(
                "every output kept (worst-actuator contrast 3.00), against without y2: 2.00"
            ),
            "{kept}"
        );
        // A sensor that does not vary is named as one, not as unexplained excitation.
        let mut dead = coh(&[0.8, 0.0, 0.9]);
        dead[1].silent = true;
        let r = reason(&dead, &tried, 1);
        assert!(
            r.starts_with("y2 (does not vary) dropped: a sensor that does not vary (dead, disconnected or stuck); without it"),
            "{r}"
        );
    }
}
