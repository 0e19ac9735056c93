//! The exogenous Markov chain: a validated row-stochastic sparse matrix.

use super::error::StochasticError;

/// Tolerance on the sum of a transition row.
pub const ROW_SUM_TOLERANCE: f64 = 1e-9;

/// A finite Markov chain: a row-stochastic sparse matrix `P(j | i)` (compressed rows).
///
/// ```
/// use dp_solver::stochastic::MarkovChain;
/// let chain = MarkovChain::from_rows(vec![vec![(0, 0.25), (1, 0.75)], vec![(1, 1.0)]]).unwrap();
/// assert_eq!(chain.len(), 2);
/// assert_eq!(chain.row(0).1, &[0.25, 0.75]);
/// assert!(MarkovChain::from_rows(vec![vec![(0, 0.5)]]).is_err()); // sums to 0.5
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MarkovChain {
    start: Vec<usize>,
    next: Vec<u32>,
    prob: Vec<f64>,
}

impl MarkovChain {
    /// Builds the chain from one list of `(next state, probability)` per state. Repeated next
    /// states are merged and zero probabilities dropped; every row must sum to 1 within
    /// [`ROW_SUM_TOLERANCE`].
    pub fn from_rows(rows: Vec<Vec<(usize, f64)>>) -> Result<Self, StochasticError> {
        let n = rows.len();
        if n == 0 {
            return Err(StochasticError::InvalidOption(
                "a Markov chain needs at least one state".into(),
            ));
        }
        if n > u32::MAX as usize {
            return Err(StochasticError::InvalidOption(
                "too many Markov states".into(),
            ));
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut next = Vec::new();
        let mut prob = Vec::new();
        start.push(0);
        for (i, mut row) in rows.into_iter().enumerate() {
            let bad = |reason: String| StochasticError::InvalidRow { row: i, reason };
            row.sort_by_key(|&(j, _)| j);
            let mut sum = 0.0;
            let mut last: Option<usize> = None;
            for (j, p) in row {
                if j >= n {
                    return Err(bad(format!("next state {j} is not below {n}")));
                }
                if !p.is_finite() || p < 0.0 {
                    return Err(bad(format!(
                        "probability {p} of next state {j} is not a finite non-negative number"
                    )));
                }
                sum += p;
                if p == 0.0 {
                    continue;
                }
                if last == Some(j) {
                    *prob.last_mut().expect("a merged entry exists") += p;
                } else {
                    next.push(j as u32);
                    prob.push(p);
                    last = Some(j);
                }
            }
            if (sum - 1.0).abs() > ROW_SUM_TOLERANCE {
                return Err(bad(format!("probabilities sum to {sum}, not 1")));
            }
            start.push(next.len());
        }
        Ok(Self { start, next, prob })
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.start.len() - 1
    }

    /// Always false: a chain has at least one state.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Number of non-zero transition probabilities.
    pub fn nonzeros(&self) -> usize {
        self.prob.len()
    }

    /// Row `i`: the next states and their probabilities.
    pub fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let (a, b) = (self.start[i], self.start[i + 1]);
        (&self.next[a..b], &self.prob[a..b])
    }
}
