//! `flotilla sim --pull SITE[@DELAY]`: a hand takes the module at a site out of the finished
//! structure, `DELAY` seconds of pool time after it is first complete; the run then ends only
//! once the coordinator has seen the loss and the site is filled again.

use std::str::FromStr;

/// One pull: a site, and the pool seconds after the first completion at which it happens.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PullSpec {
    pub site: usize,
    pub delay_s: f64,
}

/// How long after completion a pull waits when `@DELAY` is not given.
const DEFAULT_DELAY_S: f64 = 5.0;
/// Longest delay accepted (a day of pool time).
const MAX_DELAY_S: f64 = 86_400.0;

impl FromStr for PullSpec {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let (site, delay) = match text.split_once('@') {
            Some((site, delay)) => (site, Some(delay)),
            None => (text, None),
        };
        let site = site
            .trim()
            .parse::<usize>()
            .map_err(|e| format!("--pull takes SITE[@DELAY] with a site id, got {text:?}: {e}"))?;
        let delay_s = match delay {
            None => DEFAULT_DELAY_S,
            Some(d) => d
                .trim()
                .parse::<f64>()
                .map_err(|e| format!("--pull {text:?}: the delay must be seconds: {e}"))?,
        };
        if !(delay_s.is_finite() && (0.0..=MAX_DELAY_S).contains(&delay_s)) {
            return Err(format!(
                "--pull {text:?}: the delay {delay_s} s must lie in [0, {MAX_DELAY_S}] s"
            ));
        }
        Ok(PullSpec { site, delay_s })
    }
}

/// The pulls of a run and how far they have come.
#[derive(Debug, Clone, Default)]
pub struct Pulls {
    pending: Vec<PullSpec>,
    complete_at_s: Option<f64>,
    performed: usize,
    /// A pull was asked for and the structure has not been seen incomplete since.
    unseen: bool,
}

impl Pulls {
    pub fn new(specs: &[PullSpec]) -> Self {
        Self {
            pending: specs.to_vec(),
            complete_at_s: None,
            performed: 0,
            unseen: false,
        }
    }

    /// The sites to pull out now, at pool time `time_s`, the structure `complete` or not.
    pub fn due(&mut self, time_s: f64, complete: bool) -> Vec<usize> {
        if complete && self.complete_at_s.is_none() {
            self.complete_at_s = Some(time_s);
        }
        if !complete {
            self.unseen = false;
        }
        let Some(at) = self.complete_at_s else {
            return Vec::new();
        };
        let (due, later): (Vec<PullSpec>, Vec<PullSpec>) =
            self.pending.iter().partition(|p| time_s >= at + p.delay_s);
        self.pending = later;
        self.performed += due.len();
        self.unseen |= !due.is_empty();
        due.into_iter().map(|p| p.site).collect()
    }

    /// Whether every pull has been made and its effect seen: the structure incomplete since.
    pub fn all_made(&self) -> bool {
        self.pending.is_empty() && !self.unseen
    }

    pub fn performed(&self) -> usize {
        self.performed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pull_names_a_site_and_an_optional_delay_in_range() {
        assert_eq!(
            "3".parse(),
            Ok(PullSpec {
                site: 3,
                delay_s: 5.0
            })
        );
        assert_eq!(
            "3@0.5".parse(),
            Ok(PullSpec {
                site: 3,
                delay_s: 0.5
            })
        );
        for bad in ["", "x", "-1", "3@", "3@-1", "3@inf", "3@nan", "3@1e300"] {
            assert!(bad.parse::<PullSpec>().is_err(), "{bad:?} was accepted");
        }
    }

    #[test]
    fn pulls_fall_due_their_delay_after_the_structure_is_first_complete() {
        let mut pulls = Pulls::new(&[
            PullSpec {
                site: 1,
                delay_s: 5.0,
            },
            PullSpec {
                site: 2,
                delay_s: 10.0,
            },
        ]);
        assert!(pulls.due(100.0, false).is_empty());
        assert!(pulls.due(101.0, true).is_empty());
        assert_eq!(pulls.due(106.0, true), [1]);
        assert!(!pulls.all_made());
        assert_eq!(pulls.due(111.0, true), [2]);
        assert!(
            !pulls.all_made(),
            "not before the structure was seen incomplete"
        );
        assert!(pulls.due(111.5, true).is_empty() && !pulls.all_made());
        assert!(pulls.due(112.0, false).is_empty());
        assert!(pulls.all_made() && pulls.performed() == 2);
    }
}
