//! Channel names (units in the names) and derived channels of the benchmark
//! problems of `hsv-problems`, for `hsv solve --problem NAME -o OUT.mcap`.
//!
//! | problem | states | controls | derived | time |
//! | --- | --- | --- | --- | --- |
//! | `brachistochrone` | `x_m`, `y_m`, `v_m_s` | `theta_rad` | - | t |
//! | `zermelo` | `x`, `y`, `T` | `theta_rad` | - | s T (canonical) |
//! | `orbit-raising` | `r`, `theta_rad`, `u`, `v` | `phi_rad` | - | t (canonical) |
//! | `double-integrator-switch` | `x`, `v` | - | `u` (phase control +1, 0, -1) | t |
//! | `bryson-denham`, `bryson-denham-penalty` | `x`, `v` | `u` | - | t |
//! | `min-time-climb` | `h_m`, `v_m_s`, `gamma_rad`, `m_kg`, `T_s` | `alpha_rad` | `mach`, `mass_flow_kg_s` | s T |
//! | `shuttle-reentry`, `shuttle-reentry-heating-penalty` | `U_ft_s`, `chi_rad`, `r_ft`, `r_dot_ft_s`, `lat_rad`, `m_slug`, `lon_rad` | `cl`, `bank_rad` | `h_ft`, `v_ft_s`, `gamma_deg`, `lat_deg`, `alpha_deg`, `heat_rate_btu_ft2_s` | t |
//! | `shuttle-reentry-heating` | as above | `s_slack` (`C_L = C_L,f(x) + s^2`), `bank_rad` | as above plus `cl` | t |

use std::path::Path;

use hsv_problems::shuttle_reentry::{HeatingTreatment, ShuttleReentry};
use hsv_problems::{Benchmark, MinTimeClimb};
use hsv_tpbvp::{Problem, Solution};
use serde_json::{Map, Value, json};

use super::{ChannelSource, History, HistoryError, write_mcap};

fn strings(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

/// Fixed names, physical time = solver time (or `scale_state` x solver time).
struct Fixed {
    states: &'static [&'static str],
    controls: &'static [&'static str],
    scale_state: Option<usize>,
}

impl ChannelSource for Fixed {
    fn state_names(&self) -> Vec<String> {
        strings(self.states)
    }
    fn control_names(&self) -> Vec<String> {
        strings(self.controls)
    }
    fn time_s(&self, t: f64, x: &[f64]) -> f64 {
        match self.scale_state {
            Some(i) => t * x[i],
            None => t,
        }
    }
}

/// The double integrator: the bang-off-bang control of each phase as a
/// derived channel (the problem has no continuous control).
struct DoubleIntegrator;

impl ChannelSource for DoubleIntegrator {
    fn state_names(&self) -> Vec<String> {
        strings(&["x", "v"])
    }
    fn control_names(&self) -> Vec<String> {
        Vec::new()
    }
    fn derived_names(&self) -> Vec<String> {
        strings(&["u"])
    }
    fn derived(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        phase: usize,
        out: &mut [f64],
    ) -> Result<(), String> {
        out[0] = match phase {
            0 => 1.0,
            1 => 0.0,
            _ => -1.0,
        };
        Ok(())
    }
}

/// The minimum-time climb: Mach number (from the problem's own atmosphere,
/// through its terminal-constraint function Psi_2 = M - M_f) and fuel flow.
struct Climb(MinTimeClimb);

impl ChannelSource for Climb {
    fn state_names(&self) -> Vec<String> {
        strings(&["h_m", "v_m_s", "gamma_rad", "m_kg", "T_s"])
    }
    fn control_names(&self) -> Vec<String> {
        strings(&["alpha_rad"])
    }
    fn derived_names(&self) -> Vec<String> {
        strings(&["mach", "mass_flow_kg_s"])
    }
    fn derived(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        out: &mut [f64],
    ) -> Result<(), String> {
        let mut psi = [0.0; 3];
        self.0.constraints(t, x, &mut psi);
        out[0] = psi[1] + self.0.mach_f;
        out[1] = -self.0.rhs_physical(&x[..4], u[0])[3];
        Ok(())
    }
    fn time_s(&self, t: f64, x: &[f64]) -> f64 {
        t * x[4]
    }
}

/// The shuttle reentry (Dickmanns model states): Betts' variables, angle of attack and heating
/// rate as derived channels; with the boundary-arc treatment the solver's first control is the
/// slack `s` and the lift coefficient is derived too.
struct Shuttle(ShuttleReentry);

impl ChannelSource for Shuttle {
    fn state_names(&self) -> Vec<String> {
        strings(&[
            "U_ft_s",
            "chi_rad",
            "r_ft",
            "r_dot_ft_s",
            "lat_rad",
            "m_slug",
            "lon_rad",
        ])
    }
    fn control_names(&self) -> Vec<String> {
        match self.0.heating {
            HeatingTreatment::BoundaryArc => strings(&["s_slack", "bank_rad"]),
            _ => strings(&["cl", "bank_rad"]),
        }
    }
    fn derived_names(&self) -> Vec<String> {
        let mut d = strings(&[
            "h_ft",
            "v_ft_s",
            "gamma_deg",
            "lat_deg",
            "alpha_deg",
            "heat_rate_btu_ft2_s",
        ]);
        if self.0.heating == HeatingTreatment::BoundaryArc {
            d.push("cl".into());
        }
        d
    }
    fn derived(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        out: &mut [f64],
    ) -> Result<(), String> {
        let b = self
            .0
            .shuttle
            .betts(&hsv_dynamics::dickmanns::State::from_column_slice(x));
        out[0] = b[0];
        out[1] = b[3];
        out[2] = b[4].to_degrees();
        out[3] = b[2].to_degrees();
        out[4] = self.0.alpha_deg(x, u);
        out[5] = self.0.heat_rate(x, u);
        if self.0.heating == HeatingTreatment::BoundaryArc {
            out[6] = self.0.lift_coefficient(x, u);
        }
        Ok(())
    }
}

/// The channel source of benchmark `name` (one of [`hsv_problems::NAMES`]).
pub fn channels(name: &str) -> Option<Box<dyn ChannelSource>> {
    let fixed = |states, controls, scale_state| -> Option<Box<dyn ChannelSource>> {
        Some(Box::new(Fixed {
            states,
            controls,
            scale_state,
        }))
    };
    match name {
        "brachistochrone" => fixed(&["x_m", "y_m", "v_m_s"], &["theta_rad"], None),
        "zermelo" => fixed(&["x", "y", "T"], &["theta_rad"], Some(2)),
        "orbit-raising" => fixed(&["r", "theta_rad", "u", "v"], &["phi_rad"], None),
        "double-integrator-switch" => Some(Box::new(DoubleIntegrator)),
        "bryson-denham" | "bryson-denham-penalty" => fixed(&["x", "v"], &["u"], None),
        "min-time-climb" => MinTimeClimb::dymos()
            .ok()
            .map(|p| Box::new(Climb(p)) as Box<dyn ChannelSource>),
        "shuttle-reentry" => ShuttleReentry::betts()
            .ok()
            .map(|p| Box::new(Shuttle(p)) as Box<dyn ChannelSource>),
        "shuttle-reentry-heating" => ShuttleReentry::betts_heating_limited()
            .ok()
            .map(|p| Box::new(Shuttle(p)) as Box<dyn ChannelSource>),
        "shuttle-reentry-heating-penalty" => ShuttleReentry::betts_heating_penalty()
            .ok()
            .map(|p| Box::new(Shuttle(p)) as Box<dyn ChannelSource>),
        _ => None,
    }
}

/// The history of a benchmark solve: channels from [`channels`], the
/// constraint names of the problem, the summary with the configuration
/// echoed (`problem`, `guess`, `solver_options`) and the objectives in
/// `extra.objective`.
pub fn benchmark_history(bench: &dyn Benchmark, sol: &Solution) -> Result<History, HistoryError> {
    let name = bench.name();
    let source = channels(name).ok_or_else(|| HistoryError::BadName {
        name: name.to_string(),
        problem: "not a benchmark with known channels",
    })?;
    let mut h = History::from_solution(
        sol,
        source.as_ref(),
        &bench.constraint_names(),
        &format!("problem {name}"),
    )?;
    h.summary.config = json!({
        "problem": name,
        "guess": bench.guess_description(),
        "solver_options": format!("{:?}", bench.default_options()),
    });
    let mut objective = Map::new();
    for (n, v) in bench.objective(sol) {
        objective.insert(n.to_string(), json!(v));
    }
    h.summary
        .extra
        .insert("objective".into(), Value::Object(objective));
    Ok(h)
}

/// Solve-side helper of `hsv solve --problem NAME -o OUT.mcap`: build the
/// history of `sol` and write it to `path` atomically.
pub fn write_benchmark_mcap(
    bench: &dyn Benchmark,
    sol: &Solution,
    path: &Path,
) -> Result<(), HistoryError> {
    write_mcap(path, &benchmark_history(bench, sol)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_benchmark_has_channels_matching_its_dimensions() {
        for name in hsv_problems::NAMES {
            let p = hsv_problems::by_name(name).unwrap();
            let c = channels(name).unwrap();
            assert_eq!(c.state_names().len(), p.n_states(), "{name}");
            assert_eq!(c.control_names().len(), p.n_controls(), "{name}");
        }
        assert!(channels("nope").is_none());
    }
}
