//! Where the time of a long computation goes: named stages and their wall-clock seconds.
//!
//! Identification and design report them (`fdi identify -v`, `fdi design -v`, Python's
//! `Model.timings` and `Design.timings`) so that a user who waits can see for what, and a
//! developer can see what to make cheaper. They are measurements, not results: no model or
//! detector file holds them (those are the same on every machine), and two runs differ.

use std::time::Instant;

/// One stage: its name and its wall-clock time.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    /// What was computed (`okid gram`, `era factor`, `design score`, ...).
    pub name: String,
    /// Wall-clock seconds, summed over every time the stage ran.
    pub seconds: f64,
    /// How many times it ran (a design scores many candidates).
    pub count: usize,
}

/// Stages in the order they first ran; a stage that runs again adds to its entry.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Timings {
    /// The stages.
    pub stages: Vec<Stage>,
}

impl Timings {
    /// No stage yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Runs `f` as stage `name` and adds its time.
    pub fn time<T>(&mut self, name: &str, f: impl FnOnce() -> T) -> T {
        let start = Instant::now();
        let out = f();
        self.add(name, start.elapsed().as_secs_f64(), 1);
        out
    }

    /// Adds `seconds` over `count` runs to stage `name` (a new stage at the end if it has not
    /// run yet).
    pub fn add(&mut self, name: &str, seconds: f64, count: usize) {
        match self.stages.iter_mut().find(|s| s.name == name) {
            Some(s) => {
                s.seconds += seconds;
                s.count += count;
            }
            None => self.stages.push(Stage {
                name: name.to_string(),
                seconds,
                count,
            }),
        }
    }

    /// Adds `seconds` of one run to stage `name`, first in the order if it has not run yet
    /// (a stage that ran before those already timed: the spikes before identification).
    pub fn prepend(&mut self, name: &str, seconds: f64) {
        if self.stages.iter().any(|s| s.name == name) {
            self.add(name, seconds, 1);
        } else {
            self.stages.insert(
                0,
                Stage {
                    name: name.to_string(),
                    seconds,
                    count: 1,
                },
            );
        }
    }

    /// Adds every stage of `other`, each named `prefix` then its own name.
    pub fn merge(&mut self, prefix: &str, other: &Timings) {
        for s in &other.stages {
            self.add(&format!("{prefix}{}", s.name), s.seconds, s.count);
        }
    }

    /// The seconds of stage `name`, if it ran.
    pub fn seconds(&self, name: &str) -> Option<f64> {
        self.stages
            .iter()
            .find(|s| s.name == name)
            .map(|s| s.seconds)
    }

    /// The sum over the stages.
    pub fn total(&self) -> f64 {
        self.stages.iter().map(|s| s.seconds).sum()
    }

    /// Whether no stage ran.
    pub fn is_empty(&self) -> bool {
        self.stages.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_keep_their_first_order_and_add_up() {
        let mut t = Timings::new();
        t.add("gram", 1.0, 1);
        t.add("solve", 0.5, 1);
        t.add("gram", 2.0, 3);
        assert_eq!(t.stages.len(), 2);
        assert_eq!(t.stages[0].name, "gram");
        assert_eq!(t.stages[0].count, 4);
        assert!((t.seconds("gram").unwrap() - 3.0).abs() < 1e-12);
        assert!((t.total() - 3.5).abs() < 1e-12);
        t.prepend("spikes", 0.25);
        assert_eq!(t.stages[0].name, "spikes");
        t.prepend("gram", 1.0);
        assert_eq!((t.stages[1].name.as_str(), t.stages[1].count), ("gram", 5));
        let mut outer = Timings::new();
        outer.merge("low band: ", &t);
        assert_eq!(outer.stages[2].name, "low band: solve");
        let v = outer.time("sleep", || {
            std::thread::sleep(std::time::Duration::from_millis(20));
            7
        });
        assert_eq!(v, 7);
        let s = outer.seconds("sleep").unwrap();
        assert!((0.015..1.0).contains(&s), "{s}");
        assert_eq!(outer.seconds("nothing"), None);
    }
}
