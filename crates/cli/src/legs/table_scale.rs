//! Constant table scale factors of a leg config (`[vehicle] cl_scale`, `cd_scale`, `ct_scale`,
//! `isp_scale`; issue 8, capability 3: "a table scale factor" as a sweep parameter).
//!
//! A factor `k` multiplies one coefficient everywhere: `CL' = k_L CL`, `CD' = k_D CD` (basic
//! table and elevon increments, so the total coefficient of Eqs V.31-V.32 scales),
//! `CT' = k_T CT`, `Isp' = k_I Isp`. This is the constant case of the multiplicative
//! dispersion of `hsv_dynamics::dispersion::Dispersed` (relative error `e = k - 1`, the same
//! coefficients), applied where a solve needs it: in the tables the leg's [`Vehicle`] is built
//! from. The leg problem's vehicle type is the plain `Vehicle`, and every consumer of a solved
//! leg (the study replays and the closed loop, which wrap `&problem.model.vehicle` in their own
//! `Dispersed`; the G&C report; the guess) then sees the scaled vehicle without a second code
//! path: a wrapper on the problem alone would leave a study of a scaled leg replaying the
//! unscaled vehicle. The table values are multiplied before the interpolants are built (the
//! Hermite slopes, linear in the data, scale with them), so the scaled model equals `k` times
//! the nominal one to rounding; `tests/table_scale.rs` checks it against `Dispersed` with the
//! constant perturbation `k - 1`.
//!
//! With every factor exactly 1.0 nothing is rewritten (the vehicle is built as before, bit for
//! bit).

use hsv_dynamics::vehicle::Vehicle;

use crate::config::VehicleSection;

/// Allowed range of every factor [-].
pub const SCALE_RANGE: (f64, f64) = (0.5, 2.0);

/// The four factors of a config.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableScales {
    /// Lift coefficient (basic CL and the elevon dCL).
    pub cl: f64,
    /// Drag coefficient (basic CD and the elevon dCD).
    pub cd: f64,
    /// Air-breathing thrust coefficient CT.
    pub ct: f64,
    /// Air-breathing specific impulse.
    pub isp: f64,
}

impl TableScales {
    /// The factors of `[vehicle]`.
    pub fn of(v: &VehicleSection) -> Self {
        Self {
            cl: v.cl_scale,
            cd: v.cd_scale,
            ct: v.ct_scale,
            isp: v.isp_scale,
        }
    }

    /// Every factor exactly 1.0 (the tables are read unchanged).
    pub fn is_identity(&self) -> bool {
        [self.cl, self.cd, self.ct, self.isp]
            .iter()
            .all(|k| *k == 1.0)
    }

    /// The factor of a table's value column (`key` as in `vehicle.toml`, e.g. `aero.basic`),
    /// 1.0 for the columns not scaled (Cm, Cmq, the axes, flags).
    pub fn column_factor(&self, key: &str, column: &str) -> f64 {
        match (key, column) {
            ("aero.basic", "cl") | ("aero.elevon", "dcl") => self.cl,
            ("aero.basic", "cd") | ("aero.elevon", "dcd") => self.cd,
            ("propulsion.ct", "ct_ft2" | "ct_min_ft2" | "ct_max_ft2") => self.ct,
            ("propulsion.isp", "isp_s" | "isp_min_s" | "isp_max_s") => self.isp,
            _ => 1.0,
        }
    }

    /// The text of a CSV table file with its scaled columns multiplied: comment (`#`) and
    /// blank lines and the header kept, other cells unchanged; a scaled cell is written with
    /// the shortest round-trip format of `k * value` (a cell that is not a number is left for
    /// the table loader to report).
    pub fn scale_csv(&self, key: &str, text: &str) -> String {
        let mut out = String::with_capacity(text.len() + text.len() / 4);
        let mut factors: Option<Vec<f64>> = None;
        for line in text.lines() {
            let t = line.trim();
            if t.is_empty() || t.starts_with('#') {
                out.push_str(line);
            } else if let Some(f) = &factors {
                for (i, cell) in line.split(',').enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    let k = f.get(i).copied().unwrap_or(1.0);
                    match cell.trim().parse::<f64>() {
                        Ok(v) if k != 1.0 => out.push_str(&format!("{}", k * v)),
                        _ => out.push_str(cell),
                    }
                }
            } else {
                factors = Some(
                    line.split(',')
                        .map(|c| self.column_factor(key, c.trim()))
                        .collect(),
                );
                out.push_str(line);
            }
            out.push('\n');
        }
        out
    }
}

/// Table file name -> `vehicle.toml` key of the scaled tables, from the vehicle file's text.
fn scaled_keys(doc: &toml::Table) -> Vec<(String, &'static str)> {
    let mut v = Vec::new();
    for (sec, name, key) in [
        ("aero", "basic", "aero.basic"),
        ("aero", "elevon", "aero.elevon"),
        ("propulsion", "ct", "propulsion.ct"),
        ("propulsion", "isp", "propulsion.isp"),
    ] {
        if let Some(f) = doc
            .get(sec)
            .and_then(|s| s.get(name))
            .and_then(|t| t.get("file"))
            .and_then(|f| f.as_str())
        {
            v.push((f.to_string(), key));
        }
    }
    v
}

/// Build the vehicle of `text` (a `vehicle.toml`; table files relative to `dir`, or the
/// embedded winged cone's when `dir` is `None`) with the factors `s` applied to its tables.
/// Errors are the vehicle loader's, one line.
pub fn scaled_vehicle(
    text: &str,
    name: &str,
    dir: Option<&std::path::Path>,
    s: &TableScales,
) -> Result<Vehicle, String> {
    let doc: toml::Table =
        toml::from_str(text).map_err(|e| format!("{name}: {}", e.message().replace('\n', " ")))?;
    let keys = scaled_keys(&doc);
    let read = |rel: &str| -> Result<(String, String), (String, String)> {
        let (n, t) = match dir {
            None => hsv_dynamics::vehicle::embedded_table_files()
                .iter()
                .find(|(n, _)| *n == rel)
                .map(|(n, t)| (format!("data/winged-cone/{n} (embedded)"), t.to_string()))
                .ok_or_else(|| (rel.to_string(), "not embedded".to_string()))?,
            Some(d) => {
                let p = d.join(rel);
                let n = p.display().to_string();
                let t = std::fs::read_to_string(&p).map_err(|e| (n.clone(), e.to_string()))?;
                (n, t)
            }
        };
        Ok(match keys.iter().find(|(f, _)| f == rel) {
            Some((_, key)) => (n, s.scale_csv(key, &t)),
            None => (n, t),
        })
    };
    Vehicle::from_toml_str_with(text, name, &read).map_err(|e| e.to_string().replace('\n', " "))
}
