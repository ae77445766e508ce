//! The discrete reset controller: each state follows the trapezoidal rule on its continuous dynamics and the
//! reset law jumps the resetting states at the sample where it fires.
//!
//! Flow at sample k (h = ts/2, s = e_{k-1} + e_k):
//! `(I - h A) x_k = (I + h A) x_{k-1} + h B s`, i.e. `x_k = Φ x_{k-1} + Γ s`.
//!
//! Jump at sample k: the resetting states R (`A_rho[i] != 1`) take `x_R = A_rho x_R^-` with `x_R^-` from the
//! flow, and every other state N is re-solved from its own trapezoidal equation with the *post-reset* values:
//! `(I - h A_NN) x_N,k = (I + h A_NN) x_N,k-1 + h A_NR (x_R,k-1 + x_R,k) + h B_N s`.
//! So the states downstream of a reset state (the lead and PID after a CgLp filter) see the reset at sample k,
//! as the continuous-time reset system does. The jump is again affine: `x_k = Φ_J x_{k-1} + Γ_J s`.

use crate::antiwindup::{AntiWindup, AntiWindupLaw};
use crate::error::{Error, Result};
use crate::lti::ContinuousSs;
use nalgebra::{DMatrix, DVector};

/// A reset controller discretized for sample period `ts`.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteResetController {
    /// Flow map Φ (n x n).
    pub phi: DMatrix<f64>,
    /// Flow input Γ (n).
    pub gamma: DVector<f64>,
    /// Jump map Φ_J (n x n); equal to Φ when no state resets.
    pub phi_jump: DMatrix<f64>,
    /// Jump input Γ_J (n).
    pub gamma_jump: DVector<f64>,
    /// Output row C.
    pub c: DVector<f64>,
    /// Feedthrough D.
    pub d: f64,
    /// Sample period.
    pub ts: f64,
    /// What the integrating states do while the actuator is at its limit ([`crate::antiwindup`]; None: nothing).
    pub anti_windup: Option<AntiWindup>,
}

impl DiscreteResetController {
    /// Discretizes the reset system `(sys, A_rho)` (diagonal of A_rho, entries in [-1, 1]) for period `ts`.
    pub fn new(sys: &ContinuousSs, a_rho: &[f64], ts: f64) -> Result<Self> {
        let n = sys.order();
        if a_rho.len() != n {
            return Err(Error::invalid("A_rho", format!("{} entries", a_rho.len()), format!("needs n = {n} entries")));
        }
        if let Some(r) = a_rho.iter().find(|r| !(r.is_finite() && r.abs() <= 1.0)) {
            return Err(Error::invalid("A_rho", r, "diagonal entries must lie in [-1, 1]"));
        }
        crate::error::positive("ts", ts)?;
        let h = ts / 2.0;
        let (phi, gamma) = trapezoid(&sys.a, &sys.b, h, "I - A ts/2")?;
        let resetting: Vec<usize> = (0..n).filter(|&i| a_rho[i] != 1.0).collect();
        let (phi_jump, gamma_jump) = if resetting.is_empty() {
            (phi.clone(), gamma.clone())
        } else {
            jump(sys, a_rho, &resetting, &phi, &gamma, h)?
        };
        if phi.iter().chain(&gamma).chain(&phi_jump).chain(&gamma_jump).any(|v| !v.is_finite()) {
            return Err(Error::invalid(
                "controller",
                "non-finite discretized matrices",
                "the controller is too badly scaled or too fast for this sampling rate",
            ));
        }
        let c = sys.c.transpose();
        Ok(DiscreteResetController { phi, gamma, phi_jump, gamma_jump, c, d: sys.d, ts, anti_windup: None })
    }

    /// The controller with the anti-windup `law` on `states`, where `a_rho` is its reset matrix's diagonal
    /// (the states it names must not reset; see [`AntiWindup::new`]).
    pub fn with_anti_windup(mut self, law: AntiWindupLaw, states: &[usize], a_rho: &[f64]) -> Result<Self> {
        let resetting: Vec<bool> = a_rho.iter().map(|&r| r != 1.0).collect();
        self.anti_windup = Some(AntiWindup::new(law, states, &self.c, &resetting, self.ts)?);
        Ok(self)
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.gamma.len()
    }

    /// The output folded into the state update, as the kernels run it.
    pub fn folded(&self) -> FoldedOutput {
        let (g, gj) = (self.c.dot(&self.gamma), self.c.dot(&self.gamma_jump));
        FoldedOutput {
            cu: (self.c.transpose() * &self.phi).transpose(),
            gu_prev: g,
            gu: g + self.d,
            cu_jump: (self.c.transpose() * &self.phi_jump).transpose(),
            gu_prev_jump: gj,
            gu_jump: gj + self.d,
        }
    }
}

/// The controller's output as a function of the previous state and the two errors of the sample:
/// `u_k = cu x_{k-1} + gu_prev e_{k-1} + gu e_k` with `cu = C Φ`, `gu_prev = C Γ`, `gu = C Γ + D` on a flow, and
/// the same with `(Φ_J, Γ_J)` on a jump (`u_k = C x_k + D e_k` with `x_k = Φ x_{k-1} + Γ (e_{k-1} + e_k)`).
#[derive(Debug, Clone, PartialEq)]
pub struct FoldedOutput {
    /// `C Φ`.
    pub cu: DVector<f64>,
    /// `C Γ`.
    pub gu_prev: f64,
    /// `C Γ + D`.
    pub gu: f64,
    /// `C Φ_J`.
    pub cu_jump: DVector<f64>,
    /// `C Γ_J`.
    pub gu_prev_jump: f64,
    /// `C Γ_J + D`.
    pub gu_jump: f64,
}

/// `Φ = (I - h A)^-1 (I + h A)`, `Γ = (I - h A)^-1 h B`.
fn trapezoid(a: &DMatrix<f64>, b: &DVector<f64>, h: f64, what: &str) -> Result<(DMatrix<f64>, DVector<f64>)> {
    let n = b.len();
    if n == 0 {
        return Ok((DMatrix::zeros(0, 0), DVector::zeros(0)));
    }
    let eye = DMatrix::<f64>::identity(n, n);
    let lu = (&eye - a * h).lu();
    let singular = || Error::Singular {
        what: what.into(),
        hint: format!("the controller has a pole at 2/ts = {:e} rad/s; choose another sampling rate", 1.0 / h),
    };
    let phi = lu.solve(&(&eye + a * h)).ok_or_else(singular)?;
    let gamma = lu.solve(&(b * h)).ok_or_else(singular)?;
    Ok((phi, gamma))
}

/// The affine jump map `(Φ_J, Γ_J)` described in the module documentation.
fn jump(
    sys: &ContinuousSs,
    a_rho: &[f64],
    r: &[usize],
    phi: &DMatrix<f64>,
    gamma: &DVector<f64>,
    h: f64,
) -> Result<(DMatrix<f64>, DVector<f64>)> {
    let n = sys.order();
    let nn: Vec<usize> = (0..n).filter(|i| !r.contains(i)).collect();
    let mut phi_j = DMatrix::zeros(n, n);
    let mut gamma_j = DVector::zeros(n);
    // Post-reset resetting states as affine maps of (x_{k-1}, s).
    for &i in r {
        phi_j.set_row(i, &(phi.row(i) * a_rho[i]));
        gamma_j[i] = gamma[i] * a_rho[i];
    }
    if nn.is_empty() {
        return Ok((phi_j, gamma_j));
    }
    let a_nn = DMatrix::from_fn(nn.len(), nn.len(), |i, j| sys.a[(nn[i], nn[j])]);
    let b_n = DVector::from_fn(nn.len(), |i, _| sys.b[nn[i]]);
    let (phi_nn, gamma_n) = trapezoid(&a_nn, &b_n, h, "I - A_NN ts/2")?;
    let m_n = (DMatrix::<f64>::identity(nn.len(), nn.len()) - &a_nn * h)
        .try_inverse()
        .ok_or_else(|| Error::Singular { what: "I - A_NN ts/2".into(), hint: "choose another sampling rate".into() })?;
    // h A_NR (x_R,k-1 + x_R,k) with x_R,k = rows R of (Φ_J, Γ_J).
    let mut coupling_x = DMatrix::zeros(nn.len(), n);
    let mut coupling_s = DVector::zeros(nn.len());
    for (ii, &i) in nn.iter().enumerate() {
        for &j in r {
            let a = sys.a[(i, j)] * h;
            if a != 0.0 {
                let mut row = coupling_x.row_mut(ii);
                row += phi_j.row(j) * a;
                row[j] += a;
                coupling_s[ii] += gamma_j[j] * a;
            }
        }
    }
    let from_r = &m_n * coupling_x;
    let from_s = &m_n * coupling_s + gamma_n;
    for (ii, &i) in nn.iter().enumerate() {
        let mut row = from_r.row(ii).into_owned();
        for (jj, &j) in nn.iter().enumerate() {
            row[j] += phi_nn[(ii, jj)];
        }
        phi_j.set_row(i, &row);
        gamma_j[i] = from_s[ii];
    }
    Ok((phi_j, gamma_j))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cglp() -> (ContinuousSs, Vec<f64>) {
        let (wra, wr, wf, g) = (160.0, 172.0, 9420.0, 0.5);
        let sys = ContinuousSs::new(&[-wra, 0.0, wf, -wf], &[wra, 0.0], &[wf / wr, 1.0 - wf / wr], 0.0).unwrap();
        (sys, vec![g, 1.0])
    }

    #[test]
    fn identity_reset_matrix_gives_the_flow_exactly() {
        let (sys, _) = cglp();
        let c = DiscreteResetController::new(&sys, &[1.0, 1.0], 1e-4).unwrap();
        assert_eq!(c.phi, c.phi_jump);
        assert_eq!(c.gamma, c.gamma_jump);
    }

    #[test]
    fn jump_equals_reset_then_resolve_of_downstream_state() {
        let (sys, rho) = cglp();
        let ts = 1e-4;
        let h = ts / 2.0;
        let c = DiscreteResetController::new(&sys, &rho, ts).unwrap();
        let x_prev = DVector::from_vec(vec![0.3, -0.7]);
        let s = 0.25;
        // By hand: state 1 (GFORE) flows then resets; state 2 re-solves its trapezoid with the new x1.
        let (a11, b1) = (-160.0, 160.0);
        let x1_flow = ((1.0 + h * a11) * x_prev[0] + h * b1 * s) / (1.0 - h * a11);
        let x1 = rho[0] * x1_flow;
        let (a21, a22) = (9420.0, -9420.0);
        let x2 = ((1.0 + h * a22) * x_prev[1] + h * a21 * (x_prev[0] + x1)) / (1.0 - h * a22);
        let got = &c.phi_jump * &x_prev + &c.gamma_jump * s;
        assert!((got[0] - x1).abs() < 1e-15, "{} vs {x1}", got[0]);
        assert!((got[1] - x2).abs() < 1e-13, "{} vs {x2}", got[1]);
    }

    #[test]
    fn flow_is_the_trapezoidal_rule() {
        let sys = ContinuousSs::new(&[0.0], &[1.0], &[1.0], 0.0).unwrap();
        let c = DiscreteResetController::new(&sys, &[0.0], 0.01).unwrap();
        assert_eq!(c.phi[(0, 0)], 1.0);
        assert_eq!(c.gamma[0], 0.005);
        assert_eq!(c.phi_jump[(0, 0)], 0.0);
        assert_eq!(c.gamma_jump[0], 0.0);
    }

    #[test]
    fn rejects_bad_reset_matrix() {
        let sys = ContinuousSs::new(&[0.0], &[1.0], &[1.0], 0.0).unwrap();
        assert!(DiscreteResetController::new(&sys, &[1.5], 0.01).is_err());
        assert!(DiscreteResetController::new(&sys, &[0.0, 0.0], 0.01).is_err());
    }
}
