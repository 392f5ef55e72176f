//! Interconnection of systems by signal names (the index arithmetic lives only here).
//!
//! Every signal has exactly one source: an external input or one output of one block.
//! Each block input reads the signal of the same name. Sums and scalings are expressed
//! as static-gain blocks ([`StateSpace::gain`] with names), so that the wiring diagram of
//! a plant reads like its block diagram.
//!
//! With all blocks appended into `(A, B, C, D)` and the wiring `u_blocks = Q y_blocks +
//! R w`, the algebraic loop is `y = L (C x + D R w)` with `L = (I − D Q)⁻¹`, and
//!
//! ```text
//!   ẋ = (A + B Q L C) x + B (Q L D R + R) w.
//! ```

use super::{inverse_checked, LtiError, StateSpace};
use nalgebra::DMatrix;
use std::collections::HashMap;

enum Source {
    External(usize),
    Block(usize),
}

/// Connects `blocks` by signal names and returns the system from the external `inputs`
/// to the named `outputs` (each a block output or an external input).
///
/// # Errors
/// [`LtiError::DuplicateSignal`] if a name has two sources, [`LtiError::UnknownSignal`]
/// if a block input or a requested output has none, [`LtiError::IllPosed`] for a
/// singular algebraic loop.
pub fn connect<S: AsRef<str>>(
    blocks: &[StateSpace],
    inputs: &[S],
    outputs: &[S],
) -> Result<StateSpace, LtiError> {
    let all = blocks
        .iter()
        .fold(StateSpace::gain(DMatrix::zeros(0, 0)), |acc, b| {
            acc.append(b)
        });
    let mut sources: HashMap<&str, Source> = HashMap::new();
    for (k, name) in inputs.iter().enumerate() {
        if sources.insert(name.as_ref(), Source::External(k)).is_some() {
            return Err(LtiError::DuplicateSignal(name.as_ref().to_string()));
        }
    }
    for (j, name) in all.output_names.iter().enumerate() {
        if sources.insert(name.as_str(), Source::Block(j)).is_some() {
            return Err(LtiError::DuplicateSignal(name.clone()));
        }
    }
    let (nu, ny, nw) = (all.ninputs(), all.noutputs(), inputs.len());
    let mut q = DMatrix::zeros(nu, ny);
    let mut r = DMatrix::zeros(nu, nw);
    for (i, name) in all.input_names.iter().enumerate() {
        match sources.get(name.as_str()) {
            Some(Source::External(k)) => r[(i, *k)] = 1.0,
            Some(Source::Block(j)) => q[(i, *j)] = 1.0,
            None => return Err(LtiError::UnknownSignal(name.clone())),
        }
    }
    let loop_m = DMatrix::identity(ny, ny) - &all.d * &q;
    let l = inverse_checked(&loop_m).map_err(|rcond| LtiError::IllPosed { rcond })?;
    let lc = &l * &all.c;
    let ldr = &l * &all.d * &r;
    let a = &all.a + &all.b * &q * &lc;
    let b = &all.b * (&q * &ldr + &r);
    let n = all.nstates();
    let mut c = DMatrix::zeros(outputs.len(), n);
    let mut d = DMatrix::zeros(outputs.len(), nw);
    for (i, name) in outputs.iter().enumerate() {
        match sources.get(name.as_ref()) {
            Some(Source::External(k)) => d[(i, *k)] = 1.0,
            Some(Source::Block(j)) => {
                c.row_mut(i).copy_from(&lc.row(*j));
                d.row_mut(i).copy_from(&ldr.row(*j));
            }
            None => return Err(LtiError::UnknownSignal(name.as_ref().to_string())),
        }
    }
    StateSpace::with_names(
        a,
        b,
        c,
        d,
        inputs.iter().map(|s| s.as_ref().to_string()).collect(),
        outputs.iter().map(|s| s.as_ref().to_string()).collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::CMatrix;
    use crate::testkit::random_stable as random_system;

    #[test]
    fn connect_reproduces_feedback_loop() {
        // e = r − y; u = K e; y = G u.  Closed loop r → y is (I + G K)⁻¹ G K.
        let g = random_system(31, 3, 1, 1).named(&["u"], &["y"]).unwrap();
        let k = random_system(32, 2, 1, 1).named(&["e"], &["u"]).unwrap();
        let sum = StateSpace::gain(DMatrix::from_row_slice(1, 2, &[1.0, -1.0]))
            .named(&["r", "y"], &["e"])
            .unwrap();
        let cl = connect(&[g.clone(), k.clone(), sum], &["r"], &["y", "u"]).unwrap();
        for &w in &[0.0, 0.4, 3.0] {
            let gf = g.freq_response(w).unwrap();
            let kf = k.freq_response(w).unwrap();
            let gk = &gf * &kf;
            let inv = (CMatrix::identity(1, 1) + &gk).try_inverse().unwrap();
            let y = &inv * &gk;
            let u = &kf * &inv;
            let f = cl.freq_response(w).unwrap();
            assert!((f[(0, 0)] - y[(0, 0)]).norm() < 1e-10);
            assert!((f[(1, 0)] - u[(0, 0)]).norm() < 1e-10);
        }
    }

    #[test]
    fn wiring_errors_are_named() {
        let g = random_system(33, 1, 1, 1).named(&["u"], &["y"]).unwrap();
        assert_eq!(
            connect(std::slice::from_ref(&g), &["r"], &["y"]).unwrap_err(),
            LtiError::UnknownSignal("u".into())
        );
        assert_eq!(
            connect(std::slice::from_ref(&g), &["u", "u"], &["y"]).unwrap_err(),
            LtiError::DuplicateSignal("u".into())
        );
        assert_eq!(
            connect(&[g], &["u"], &["z"]).unwrap_err(),
            LtiError::UnknownSignal("z".into())
        );
    }
}
