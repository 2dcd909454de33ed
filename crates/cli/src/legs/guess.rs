//! The initial guess of a leg: the config's piecewise-linear alpha and
//! equivalence-ratio schedules (against time or Mach), flown open loop with
//! RK4 through the leg's own dynamics to the cutoff speed; the commanded
//! history becomes the solver's control nodes (seed V.A.3.b: a realizable
//! trajectory first).

use hsv_tpbvp::{ControlHistory, Guess, Problem};

use super::problem::LegProblem;

/// Piecewise-linear schedule, held constant beyond its ends.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    /// Breakpoints (strictly increasing).
    pub at: Vec<f64>,
    /// Values at the breakpoints.
    pub values: Vec<f64>,
}

impl Schedule {
    /// Value at `s`.
    pub fn eval(&self, s: f64) -> f64 {
        let n = self.at.len();
        if s <= self.at[0] || n == 1 {
            return self.values[0];
        }
        if s >= self.at[n - 1] {
            return self.values[n - 1];
        }
        let k = self.at.partition_point(|b| *b <= s) - 1;
        let w = (s - self.at[k]) / (self.at[k + 1] - self.at[k]);
        self.values[k] + w * (self.values[k + 1] - self.values[k])
    }
}

/// What the schedule is a function of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Against {
    /// Time from the leg start \[s\].
    Time,
    /// Mach number.
    Mach,
}

/// The guess schedules of a leg.
#[derive(Debug, Clone, PartialEq)]
pub struct GuessSchedule {
    /// Schedule variable.
    pub against: Against,
    /// Angle of attack \[rad\].
    pub alpha_rad: Schedule,
    /// Equivalence ratio [-].
    pub phi: Schedule,
    /// Optional dynamic-pressure profile \[psf\] on the same breakpoints: when
    /// given, alpha is not taken from its schedule but set by a simple
    /// tracking law (altitude command where Q(h, V) equals the profile, a
    /// flight-path-angle command toward it with time constant
    /// `track_time_constant_s`, and the alpha that gives the needed normal
    /// force), with the alpha schedule as the upper limit.
    pub q_track_psf: Option<Schedule>,
    /// Time constant of the tracking law \[s\].
    pub track_time_constant_s: f64,
}

/// Why the guess could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GuessError {
    /// The schedule does not reach the cutoff speed.
    #[error(
        "the guess schedule does not reach v_target_ft_s = {v_target} by max_time_s = {t_max} (speed {v:.1} ft/s, altitude {h:.0} ft at t = {t:.1} s): the target is unreachable from this guess"
    )]
    Unreachable {
        /// Target [ft/s].
        v_target: f64,
        /// Time limit \[s\].
        t_max: f64,
        /// Speed reached [ft/s].
        v: f64,
        /// Altitude \[ft\].
        h: f64,
        /// Time \[s\].
        t: f64,
    },
}

impl GuessSchedule {
    /// Commanded controls `(u_a, alpha)` at time `t` and state `x`.
    pub fn command(&self, p: &LegProblem, t: f64, x: &[f64]) -> [f64; 2] {
        let s = match self.against {
            Against::Time => t,
            Against::Mach => p.mach(x),
        };
        let ua = self.phi.eval(s).max(0.0).sqrt();
        let alpha_max = self.alpha_rad.eval(s);
        let alpha = match &self.q_track_psf {
            None => alpha_max,
            Some(qs) => self.track(p, x, qs.eval(s), alpha_max),
        };
        [ua, alpha]
    }

    /// The Q-tracking alpha (see [`GuessSchedule::q_track_psf`]).
    fn track(&self, p: &LegProblem, x: &[f64], q_c: f64, alpha_max: f64) -> f64 {
        let o = &p.model.options;
        let r_ref = o.planet.r_ref_ft;
        let vv = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
        let v = vv.sqrt();
        let rho_c = 2.0 * q_c / vv;
        // altitude where rho = rho_c (density decreases with altitude): bisection
        let (mut lo, mut hi) = (-2000.0f64, 400_000.0f64);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if o.atmosphere.eval(mid).density_slug_ft3 > rho_c {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let h_c = 0.5 * (lo + hi);
        let h = x[0] - r_ref;
        let vh = x[3].hypot(x[4]);
        let gam = (-x[5] / vh).atan();
        let tau = self.track_time_constant_s;
        let gam_c = ((h_c - h) / (v * tau)).atan().clamp(-0.3, 0.7);
        let g = o.planet.gravity.accel(x[0], x[2]).g_d;
        let gdot_c = ((gam_c - gam) / tau).clamp(-1.5 * g / v, 1.5 * g / v);
        let m = x[6];
        let at = o.atmosphere.eval(h);
        let q = 0.5 * at.density_slug_ft3 * vv;
        let mach = v / at.speed_of_sound_ft_s;
        let re = hsv_dynamics::vehicle_model::VehicleModel::reference(&p.model.vehicle);
        let mut log = hsv_dynamics::vehicle::OutOfRangeLog::new();
        let a0 = x[7];
        let aero = p.model.vehicle.aero(mach, a0, 0.0, &mut log);
        let ua = x[8];
        let pr = p.model.vehicle.propulsion(ua * ua, mach, q, &mut log);
        let thrust = q * pr.ct_ft2;
        let need = m * (v * gdot_c + (g - vv / x[0]) * gam.cos());
        let have = q * re.s_ref_ft2 * aero.cl + thrust * a0.sin();
        let slope = q * re.s_ref_ft2 * aero.dcl[1] + thrust * a0.cos();
        let a = a0 + (need - have) / slope.max(1.0);
        a.clamp(-0.035, alpha_max)
    }

    /// Fly the schedule from the problem's initial state to the cutoff and
    /// return the guess with `intervals` control intervals.
    pub fn build(&self, p: &LegProblem, intervals: usize) -> Result<Guess, GuessError> {
        let dt = 0.5;
        let mut x = p.x0;
        let mut t = 0.0;
        let mut hist: Vec<[f64; 2]> = Vec::new();
        let mut k = [[0.0; 9]; 4];
        // the solver's controls: with the Q-hold loop on, the alpha control is
        // the feed-forward around it (LegProblem::feedforward_alpha)
        let control = |t: f64, x: &[f64; 9]| {
            let mut u = self.command(p, t, x);
            u[1] = p.feedforward_alpha(x, u[1]);
            u
        };
        let f = |t: f64, x: &[f64; 9], out: &mut [f64; 9]| {
            let u = control(t, x);
            p.dynamics(t, x, &u, 0, out);
        };
        let fail = |x: &[f64; 9], t: f64| GuessError::Unreachable {
            v_target: p.v_target_ft_s,
            t_max: p.max_time_s,
            v: (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt(),
            h: x[0] - p.model.options.planet.r_ref_ft,
            t,
        };
        loop {
            hist.push(control(t, &x));
            if p.cutoff(t, &x) >= 0.0 {
                break;
            }
            if t > p.max_time_s || x.iter().any(|v| !v.is_finite()) {
                return Err(fail(&x, t));
            }
            f(t, &x, &mut k[0]);
            let mut y = [0.0; 9];
            for i in 0..9 {
                y[i] = x[i] + 0.5 * dt * k[0][i];
            }
            f(t + 0.5 * dt, &y, &mut k[1]);
            for i in 0..9 {
                y[i] = x[i] + 0.5 * dt * k[1][i];
            }
            f(t + 0.5 * dt, &y, &mut k[2]);
            for i in 0..9 {
                y[i] = x[i] + dt * k[2][i];
            }
            f(t + dt, &y, &mut k[3]);
            for i in 0..9 {
                x[i] += dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
            }
            t += dt;
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(fail(&x, t));
        }
        let t_f = t.max(dt);
        let interp = |tt: f64, u: &mut [f64]| {
            let s = (tt / dt).clamp(0.0, (hist.len() - 1) as f64);
            let i0 = (s.floor() as usize).min(hist.len() - 1);
            let i1 = (i0 + 1).min(hist.len() - 1);
            let w = s - i0 as f64;
            for j in 0..2 {
                u[j] = hist[i0][j] + w * (hist[i1][j] - hist[i0][j]);
            }
        };
        Ok(Guess {
            controls: ControlHistory::uniform(2, t_f, intervals, interp),
            switches: vec![],
            params: vec![],
        })
    }
}
