//! One system, many reduced orders: split and balance once.

use super::balanced::{balanced_realization, truncate_balanced, Balanced};
use super::hankel::hankel_of_balanced;
use super::split::{stable_antistable_split, StableSplit};
use super::{Method, ReduceError, Reduced};
use crate::lti::{StateSpace, DEFAULT_STABILITY_MARGIN};

/// Precomputed stable/antistable split and balanced realization of the stable part of a
/// system, from which reduced models of any order are cut cheaply (an order search calls
/// [`Reducer::reduce`] once per candidate order; the `O(n³)` Lyapunov and SVD work is
/// done once in [`Reducer::new`]).
#[derive(Debug, Clone)]
pub struct Reducer {
    sys: StateSpace,
    split: StableSplit,
    balanced: Option<Balanced>,
}

impl Reducer {
    /// Splits `sys` into stable and antistable parts
    /// ([`super::stable_antistable_split`] with [`DEFAULT_STABILITY_MARGIN`]) and balances
    /// the stable part ([`super::balanced_realization`]).
    ///
    /// # Errors
    /// Kernel failures of the split or of the balancing.
    pub fn new(sys: &StateSpace) -> Result<Self, ReduceError> {
        let split = stable_antistable_split(sys, DEFAULT_STABILITY_MARGIN)?;
        let balanced = if split.stable.nstates() > 0 {
            Some(balanced_realization(&split.stable)?)
        } else {
            None
        };
        Ok(Self {
            sys: sys.clone(),
            split,
            balanced,
        })
    }

    /// Hankel singular values of the stable part, descending (empty if it has no state).
    pub fn hsv(&self) -> &[f64] {
        self.balanced.as_ref().map_or(&[], |b| b.hsv.as_slice())
    }

    /// Number of antistable states, which every reduced model keeps.
    pub fn n_unstable(&self) -> usize {
        self.split.unstable.nstates()
    }

    /// The stable/antistable split.
    pub fn split(&self) -> &StableSplit {
        &self.split
    }

    /// Reduced model of total order `r` by `method`; see [`super::balanced_truncation`]
    /// and [`super::hankel_norm_approx`] for the mathematics and the bounds.
    ///
    /// # Errors
    /// [`ReduceError::OrderBelowUnstable`] if `r` is below [`Reducer::n_unstable`];
    /// method failures.
    pub fn reduce(&self, r: usize, method: Method) -> Result<Reduced, ReduceError> {
        let nu = self.n_unstable();
        if r < nu {
            return Err(ReduceError::OrderBelowUnstable {
                order: r,
                unstable: nu,
            });
        }
        let hsv = self.hsv().to_vec();
        let bal = match &self.balanced {
            Some(b) if r < self.sys.nstates() => b,
            _ => {
                return Ok(Reduced {
                    sys: self.sys.clone(),
                    stable: self.split.stable.clone(),
                    order: self.sys.nstates(),
                    method,
                    hsv,
                    n_unstable: nu,
                    lower_bound: 0.0,
                    error_bound: 0.0,
                })
            }
        };
        let (gs, lower_bound, error_bound) = match method {
            Method::Balanced => truncate_balanced(bal, r - nu),
            Method::Hankel => hankel_of_balanced(bal, r - nu)?,
        };
        let reduced = if nu == 0 {
            gs.clone()
        } else {
            gs.parallel(&self.split.unstable)
                .expect("stable and antistable parts of one system have equal shapes")
        };
        Ok(Reduced {
            order: reduced.nstates(),
            sys: reduced,
            stable: gs,
            method,
            hsv,
            n_unstable: nu,
            lower_bound,
            error_bound,
        })
    }

    /// The actual error `‖G − G_r‖∞` of a model cut by this reducer, by
    /// [`super::hinf_error`]'s method without repeating the split.
    ///
    /// # Errors
    /// [`ReduceError::Norm`] if the norm computation fails.
    pub fn hinf_error(&self, reduced: &Reduced) -> Result<f64, ReduceError> {
        super::stable_hinf_error(&self.split.stable, &reduced.stable)
    }

    /// [`Reducer::reduce`] with [`Method::Balanced`].
    ///
    /// # Errors
    /// As [`Reducer::reduce`].
    pub fn balanced_truncation(&self, r: usize) -> Result<Reduced, ReduceError> {
        self.reduce(r, Method::Balanced)
    }

    /// [`Reducer::reduce`] with [`Method::Hankel`].
    ///
    /// # Errors
    /// As [`Reducer::reduce`].
    pub fn hankel_norm_approx(&self, r: usize) -> Result<Reduced, ReduceError> {
        self.reduce(r, Method::Hankel)
    }
}
