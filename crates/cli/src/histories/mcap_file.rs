//! The MCAP form of a [`History`]: JSON messages described by JSON schemas
//! (`jsonschema` encoding), zstd-compressed chunks, `log_time` = simulation
//! time in ns. Topics (full description in `docs/MCAP.md`):
//!
//! | topic | schema | one message per | log_time |
//! | --- | --- | --- | --- |
//! | `/trajectory` | `hsv.Trajectory` | sample: `time_s`, `phase`, states, derived | sample time |
//! | `/controls` | `hsv.Controls` | sample: `time_s`, `phase`, controls | sample time |
//! | `/costates` | `hsv.Costates` | sample: `time_s`, `phase`, `lambda_*`, `Lambda_*__*` | sample time |
//! | `/solver/iterations` | `hsv.Iteration` | solver iteration | wall time since the solve started |
//! | `/summary` | `hsv.Summary` | file (last message) | final time |
//!
//! Non-finite values are written as JSON `null` and read back as NaN.
//! The file is assembled in memory and written with
//! [`crate::output::write_atomic`], so an existing file is only ever
//! replaced by a complete one.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use hsv_tpbvp::IterationRecord;
use mcap::Compression;
use mcap::records::MessageHeader;
use serde_json::{Map, Value, json};

use super::{History, HistoryError, Named, RESERVED, Series, Summary};

/// Topic of the states and derived channels.
pub const TOPIC_TRAJECTORY: &str = "/trajectory";
/// Topic of the controls.
pub const TOPIC_CONTROLS: &str = "/controls";
/// Topic of the costates and constraint adjoints.
pub const TOPIC_COSTATES: &str = "/costates";
/// Topic of the solver's iteration record.
pub const TOPIC_ITERATIONS: &str = "/solver/iterations";
/// Topic of the summary.
pub const TOPIC_SUMMARY: &str = "/summary";
/// Schema draft named by every schema's `$schema`.
pub const JSON_SCHEMA_DRAFT: &str = "https://json-schema.org/draft/2020-12/schema";

/// The numeric fields of an iteration message, in order, with descriptions.
const ITERATION_FIELDS: &[(&str, &str, bool)] = &[
    ("iteration", "iteration number (0 = initial guess)", true),
    ("level", "mesh level (0 = initial spacing)", true),
    ("nodes", "control nodes", true),
    ("cost", "cost J", false),
    (
        "final_time",
        "cutoff time tau (solver's independent variable)",
        false,
    ),
    (
        "violation",
        "scaled terminal violation max |Psi_i / psi_ref_i|",
        false,
    ),
    (
        "optimality",
        "optimality measure Q = I_JJ + g^T V g - C^T B C",
        false,
    ),
    ("alpha", "cost gain alpha (C_J) of the step taken", false),
    ("trust", "trust radius after the step", false),
    (
        "rejections",
        "rejected trials before the accepted step",
        true,
    ),
    ("fevals", "cumulative right-hand-side evaluations", true),
    ("jevals", "cumulative Jacobian evaluations", true),
    ("wall_s", "wall time since the solve started, s", false),
];

fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

fn nums(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| num(x)).collect())
}

fn ns(t_s: f64) -> u64 {
    // times are checked finite and in [0, 1.8e10] s when the history is built
    (t_s.max(0.0) * 1e9).round() as u64
}

fn number_schema(description: &str) -> Value {
    json!({"type": ["number", "null"], "description": description})
}

fn sample_schema(title: &str, description: &str, groups: &[(&Series, &str)]) -> Value {
    let mut props = Map::new();
    props.insert(
        "time_s".into(),
        json!({"type": "number", "description": "simulation time, s"}),
    );
    props.insert(
        "phase".into(),
        json!({"type": "integer", "minimum": 0, "description": "phase: switch times passed"}),
    );
    let mut required = vec![json!("time_s"), json!("phase")];
    for (series, kind) in groups {
        for name in series.names() {
            let unit = super::naming::split_unit(name)
                .1
                .unwrap_or_else(|| "dimensionless or canonical".into());
            props.insert(
                name.clone(),
                number_schema(&format!("{kind}; unit: {unit}")),
            );
            required.push(json!(name));
        }
    }
    json!({
        "$schema": JSON_SCHEMA_DRAFT,
        "title": title,
        "description": description,
        "type": "object",
        "properties": props,
        "required": required,
    })
}

fn iteration_schema() -> Value {
    let mut props = Map::new();
    for (name, description, integer) in ITERATION_FIELDS {
        let v = if *integer {
            json!({"type": "integer", "minimum": 0, "description": description})
        } else {
            number_schema(description)
        };
        props.insert((*name).into(), v);
    }
    json!({
        "$schema": JSON_SCHEMA_DRAFT,
        "title": "hsv.Iteration",
        "description": "one steepest-descent iteration (hsv_tpbvp::IterationRecord)",
        "type": "object",
        "properties": props,
        "required": ITERATION_FIELDS.iter().map(|f| f.0).collect::<Vec<_>>(),
    })
}

fn summary_schema() -> Value {
    let names = json!({"type": "array", "items": {"type": "string"}});
    let numbers = json!({"type": "array", "items": {"type": ["number", "null"]}});
    json!({
        "$schema": JSON_SCHEMA_DRAFT,
        "title": "hsv.Summary",
        "description": "the solve at a glance, with the configuration echoed",
        "type": "object",
        "properties": {
            "source": {"type": "string", "description": "what was solved (problem NAME, leg N)"},
            "converged": {"type": "boolean"},
            "iterations": {"type": "integer", "minimum": 0},
            "wall_s": number_schema("solver wall time, s"),
            "cost": number_schema("cost J"),
            "final_time_s": number_schema("physical final time, s"),
            "violation": number_schema("scaled terminal violation"),
            "optimality": number_schema("final optimality measure Q"),
            "terminal": {"type": "object", "additionalProperties": {"type": ["number", "null"]},
                         "description": "terminal constraints Psi by name"},
            "multipliers": numbers,
            "switch_times_s": numbers,
            "params": numbers,
            "samples": {"type": "integer", "minimum": 0, "description": "messages per sampled topic"},
            "channels": {
                "type": "object",
                "description": "channel names in order, per group",
                "properties": {
                    "states": names, "derived": names, "controls": names,
                    "costates": names, "constraints": names
                },
                "required": ["states", "derived", "controls", "costates", "constraints"]
            },
            "config": {"description": "the configuration the solve ran with (any JSON)"},
            "extra": {"type": "object", "description": "further figures by name"}
        },
        "required": ["source", "converged", "iterations", "wall_s", "cost", "final_time_s",
                     "violation", "optimality", "terminal", "multipliers", "switch_times_s",
                     "params", "samples", "channels", "config", "extra"],
    })
}

fn push_sample(buf: &mut String, t: f64, phase: usize, groups: &[(&Series, usize)]) {
    use std::fmt::Write;
    buf.clear();
    buf.push_str("{\"time_s\":");
    buf.push_str(&num(t).to_string());
    let _ = write!(buf, ",\"phase\":{phase}");
    for (series, k) in groups {
        for (name, &v) in series.names().iter().zip(series.row(*k)) {
            buf.push(',');
            buf.push_str(&Value::String(name.clone()).to_string());
            buf.push(':');
            buf.push_str(&num(v).to_string());
        }
    }
    buf.push('}');
}

fn iteration_json(r: &IterationRecord) -> Value {
    json!({
        "iteration": r.iteration, "level": r.level, "nodes": r.nodes,
        "cost": num(r.cost), "final_time": num(r.final_time), "violation": num(r.violation),
        "optimality": num(r.optimality), "alpha": num(r.alpha), "trust": num(r.trust),
        "rejections": r.rejections, "fevals": r.fevals, "jevals": r.jevals,
        "wall_s": num(r.wall_s),
    })
}

/// The `/summary` message of a history's MCAP file as JSON (the layout of
/// docs/MCAP.md); the Python reader returns the same object.
pub fn summary_json(h: &History) -> Value {
    let s = &h.summary;
    let mut terminal = Map::new();
    for t in &s.terminal {
        terminal.insert(t.name.clone(), num(t.value));
    }
    json!({
        "source": s.source,
        "converged": s.converged,
        "iterations": s.iterations,
        "wall_s": num(s.wall_s),
        "cost": num(s.cost),
        "final_time_s": num(s.final_time_s),
        "violation": num(s.violation),
        "optimality": num(s.optimality),
        "terminal": terminal,
        "multipliers": nums(&s.multipliers),
        "switch_times_s": nums(&s.switch_times_s),
        "params": nums(&s.params),
        "samples": h.len(),
        "channels": {
            "states": h.states.names(),
            "derived": h.derived.names(),
            "controls": h.controls.names(),
            "costates": h.costates.names(),
            "constraints": s.terminal.iter().map(|t| t.name.as_str()).collect::<Vec<_>>(),
        },
        "config": s.config,
        "extra": s.extra,
    })
}

fn check_history(h: &History) -> Result<(), HistoryError> {
    let rows = h.time_s.len();
    for (what, s) in [
        ("states", &h.states),
        ("derived", &h.derived),
        ("controls", &h.controls),
        ("costates", &h.costates),
    ] {
        super::check_shape(what, s.values().len(), rows, s.width())?;
    }
    super::check_shape("phase", h.phase.len(), rows, 1)?;
    for (index, &t) in h.time_s.iter().enumerate() {
        if !(t.is_finite() && (0.0..=1.8e10).contains(&t)) {
            return Err(HistoryError::Time { index, time_s: t });
        }
    }
    Ok(())
}

/// Encode a history as MCAP bytes (see the module docs for the layout).
pub fn to_mcap_bytes(h: &History) -> Result<Vec<u8>, mcap::McapError> {
    let mut w = mcap::WriteOptions::new()
        .compression(Some(Compression::Zstd))
        .profile("")
        .library(format!("hsv {}", env!("CARGO_PKG_VERSION")))
        .create(Cursor::new(Vec::new()))?;
    let meta = BTreeMap::new();
    let channel = |w: &mut mcap::Writer<Cursor<Vec<u8>>>, topic: &str, schema: Value| {
        let title = schema["title"].as_str().unwrap_or(topic).to_string();
        let sid = w.add_schema(&title, "jsonschema", schema.to_string().as_bytes())?;
        w.add_channel(sid, topic, "json", &meta)
    };
    let traj = channel(
        &mut w,
        TOPIC_TRAJECTORY,
        sample_schema(
            "hsv.Trajectory",
            "states and derived quantities at one sample",
            &[(&h.states, "state"), (&h.derived, "derived")],
        ),
    )?;
    let ctrl = channel(
        &mut w,
        TOPIC_CONTROLS,
        sample_schema(
            "hsv.Controls",
            "controls at one sample",
            &[(&h.controls, "control")],
        ),
    )?;
    let cost = channel(
        &mut w,
        TOPIC_COSTATES,
        sample_schema(
            "hsv.Costates",
            "costates lambda_<state> and constraint adjoints Lambda_<constraint>__<state> \
             (Eqs V.42-V.46), in the solver's independent variable",
            &[(&h.costates, "costate")],
        ),
    )?;
    let iter = channel(&mut w, TOPIC_ITERATIONS, iteration_schema())?;
    let summ = channel(&mut w, TOPIC_SUMMARY, summary_schema())?;

    let mut buf = String::new();
    for k in 0..h.len() {
        let t = h.time_s[k];
        let header = |channel_id| MessageHeader {
            channel_id,
            sequence: k as u32,
            log_time: ns(t),
            publish_time: ns(t),
        };
        push_sample(&mut buf, t, h.phase[k], &[(&h.states, k), (&h.derived, k)]);
        w.write_to_known_channel(&header(traj), buf.as_bytes())?;
        push_sample(&mut buf, t, h.phase[k], &[(&h.controls, k)]);
        w.write_to_known_channel(&header(ctrl), buf.as_bytes())?;
        push_sample(&mut buf, t, h.phase[k], &[(&h.costates, k)]);
        w.write_to_known_channel(&header(cost), buf.as_bytes())?;
    }
    for (k, r) in h.iterations.iter().enumerate() {
        let t = ns(if r.wall_s.is_finite() { r.wall_s } else { 0.0 });
        let header = MessageHeader {
            channel_id: iter,
            sequence: k as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&header, iteration_json(r).to_string().as_bytes())?;
    }
    let t_end = ns(h.time_s.last().copied().unwrap_or(0.0));
    let header = MessageHeader {
        channel_id: summ,
        sequence: 0,
        log_time: t_end,
        publish_time: t_end,
    };
    w.write_to_known_channel(&header, summary_json(h).to_string().as_bytes())?;
    w.finish()?;
    Ok(w.into_inner().into_inner())
}

/// Write `h` to `path` as an MCAP file, atomically (temp file + rename in
/// the same directory): on any error the previous file, if any, is intact.
pub fn write_mcap(path: &Path, h: &History) -> Result<(), HistoryError> {
    check_history(h)?;
    let label = path.display().to_string();
    let bytes = to_mcap_bytes(h).map_err(|source| HistoryError::Mcap {
        path: label.clone(),
        source,
    })?;
    crate::output::write_atomic(path, &bytes).map_err(|source| HistoryError::Io {
        path: label,
        source,
    })
}

/// Read a history written by [`write_mcap`].
pub fn read_mcap(path: &Path) -> Result<History, HistoryError> {
    let label = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| HistoryError::Io {
        path: label.clone(),
        source,
    })?;
    from_mcap_bytes(&bytes, &label)
}

/// Times, phases and one value vector per channel group of a sampled topic.
type Samples = (Vec<f64>, Vec<usize>, Vec<Vec<f64>>);

struct Reader<'a> {
    path: &'a str,
}

impl Reader<'_> {
    fn err(&self, topic: &str, index: usize, problem: impl Into<String>) -> HistoryError {
        HistoryError::Message {
            path: self.path.to_string(),
            topic: topic.to_string(),
            index,
            problem: problem.into(),
        }
    }

    fn number(
        &self,
        v: &Value,
        topic: &str,
        index: usize,
        field: &str,
    ) -> Result<f64, HistoryError> {
        match v.get(field) {
            Some(Value::Null) => Ok(f64::NAN),
            Some(x) => x
                .as_f64()
                .ok_or_else(|| self.err(topic, index, format!("field {field} is not a number"))),
            None => Err(self.err(topic, index, format!("field {field} is missing"))),
        }
    }

    fn count(
        &self,
        v: &Value,
        topic: &str,
        index: usize,
        field: &str,
    ) -> Result<usize, HistoryError> {
        v.get(field)
            .and_then(Value::as_u64)
            .map(|x| x as usize)
            .ok_or_else(|| {
                self.err(
                    topic,
                    index,
                    format!("field {field} is missing or not a non-negative integer"),
                )
            })
    }

    fn names(&self, v: &Value, group: &str) -> Result<Vec<String>, HistoryError> {
        v.get("channels")
            .and_then(|c| c.get(group))
            .and_then(Value::as_array)
            .and_then(|a| a.iter().map(|s| s.as_str().map(String::from)).collect())
            .ok_or_else(|| {
                self.err(
                    TOPIC_SUMMARY,
                    0,
                    format!("channels.{group} is missing or not an array of strings"),
                )
            })
    }

    fn numbers(&self, v: &Value, field: &str) -> Result<Vec<f64>, HistoryError> {
        let a = v.get(field).and_then(Value::as_array).ok_or_else(|| {
            self.err(
                TOPIC_SUMMARY,
                0,
                format!("field {field} is missing or not an array"),
            )
        })?;
        a.iter()
            .map(|x| match x {
                Value::Null => Ok(f64::NAN),
                x => x.as_f64().ok_or_else(|| {
                    self.err(
                        TOPIC_SUMMARY,
                        0,
                        format!("field {field} holds a non-number"),
                    )
                }),
            })
            .collect()
    }

    /// Samples of one topic: times, phases and the named channels' values.
    fn samples(
        &self,
        topic: &str,
        messages: &[Value],
        groups: &[&[String]],
    ) -> Result<Samples, HistoryError> {
        let mut times = Vec::with_capacity(messages.len());
        let mut phases = Vec::with_capacity(messages.len());
        let mut values: Vec<Vec<f64>> = groups
            .iter()
            .map(|g| Vec::with_capacity(g.len() * messages.len()))
            .collect();
        for (k, m) in messages.iter().enumerate() {
            times.push(self.number(m, topic, k, "time_s")?);
            phases.push(self.count(m, topic, k, "phase")?);
            for (g, out) in groups.iter().zip(values.iter_mut()) {
                for name in g.iter() {
                    out.push(self.number(m, topic, k, name)?);
                }
            }
        }
        Ok((times, phases, values))
    }
}

/// Decode MCAP bytes written by [`to_mcap_bytes`]; `path` labels errors.
pub fn from_mcap_bytes(bytes: &[u8], path: &str) -> Result<History, HistoryError> {
    let rd = Reader { path };
    let mut topics: BTreeMap<String, Vec<(u32, Value)>> = BTreeMap::new();
    let stream = mcap::MessageStream::new(bytes).map_err(|source| HistoryError::Mcap {
        path: path.to_string(),
        source,
    })?;
    for message in stream {
        let message = message.map_err(|source| HistoryError::Mcap {
            path: path.to_string(),
            source,
        })?;
        let topic = message.channel.topic.clone();
        let list = topics.entry(topic.clone()).or_default();
        let index = list.len();
        let value: Value = serde_json::from_slice(&message.data)
            .map_err(|e| rd.err(&topic, index, format!("not JSON: {e}")))?;
        list.push((message.sequence, value));
    }
    let mut take = |topic: &str| -> Result<Vec<Value>, HistoryError> {
        let mut list = topics
            .remove(topic)
            .ok_or_else(|| HistoryError::MissingTopic {
                path: path.to_string(),
                topic: topic.to_string(),
            })?;
        list.sort_by_key(|(seq, _)| *seq);
        Ok(list.into_iter().map(|(_, v)| v).collect())
    };
    let summary_msgs = take(TOPIC_SUMMARY)?;
    let s = summary_msgs
        .last()
        .ok_or_else(|| rd.err(TOPIC_SUMMARY, 0, "no summary message"))?;
    let state_names = rd.names(s, "states")?;
    let derived_names = rd.names(s, "derived")?;
    let control_names = rd.names(s, "controls")?;
    let costate_names = rd.names(s, "costates")?;
    let constraint_names = rd.names(s, "constraints")?;
    for name in state_names
        .iter()
        .chain(&derived_names)
        .chain(&control_names)
        .chain(&costate_names)
    {
        if RESERVED.contains(&name.as_str()) {
            return Err(rd.err(
                TOPIC_SUMMARY,
                0,
                format!("channel name {name:?} is reserved"),
            ));
        }
    }
    let samples = rd.count(s, TOPIC_SUMMARY, 0, "samples")?;

    let traj = take(TOPIC_TRAJECTORY)?;
    let ctrl = take(TOPIC_CONTROLS)?;
    let cost = take(TOPIC_COSTATES)?;
    for (topic, list) in [
        (TOPIC_TRAJECTORY, &traj),
        (TOPIC_CONTROLS, &ctrl),
        (TOPIC_COSTATES, &cost),
    ] {
        if list.len() != samples {
            return Err(rd.err(
                topic,
                list.len(),
                format!("{} messages, the summary says {samples}", list.len()),
            ));
        }
    }
    let (time_s, phase, mut tv) =
        rd.samples(TOPIC_TRAJECTORY, &traj, &[&state_names, &derived_names])?;
    let (tc, _, mut cv) = rd.samples(TOPIC_CONTROLS, &ctrl, &[&control_names])?;
    let (tl, _, mut lv) = rd.samples(TOPIC_COSTATES, &cost, &[&costate_names])?;
    for (topic, other) in [(TOPIC_CONTROLS, &tc), (TOPIC_COSTATES, &tl)] {
        if let Some(k) = (0..samples).find(|&k| other[k].to_bits() != time_s[k].to_bits()) {
            return Err(rd.err(
                topic,
                k,
                format!(
                    "time_s {} differs from {TOPIC_TRAJECTORY}'s {}",
                    other[k], time_s[k]
                ),
            ));
        }
    }
    let derived_values = tv.pop().unwrap_or_default();
    let state_values = tv.pop().unwrap_or_default();
    let shape = |e: HistoryError| rd.err(TOPIC_SUMMARY, 0, e.to_string());
    let states = Series::new("states", state_names, state_values, samples).map_err(shape)?;
    let derived = Series::new("derived", derived_names, derived_values, samples).map_err(shape)?;
    let controls = Series::new(
        "controls",
        control_names,
        cv.pop().unwrap_or_default(),
        samples,
    )
    .map_err(shape)?;
    let costates = Series::new(
        "costates",
        costate_names,
        lv.pop().unwrap_or_default(),
        samples,
    )
    .map_err(shape)?;

    let mut iterations = Vec::new();
    for (k, m) in take(TOPIC_ITERATIONS)?.iter().enumerate() {
        let t = TOPIC_ITERATIONS;
        iterations.push(IterationRecord {
            iteration: rd.count(m, t, k, "iteration")?,
            level: rd.count(m, t, k, "level")?,
            nodes: rd.count(m, t, k, "nodes")?,
            cost: rd.number(m, t, k, "cost")?,
            final_time: rd.number(m, t, k, "final_time")?,
            violation: rd.number(m, t, k, "violation")?,
            optimality: rd.number(m, t, k, "optimality")?,
            alpha: rd.number(m, t, k, "alpha")?,
            trust: rd.number(m, t, k, "trust")?,
            rejections: rd.count(m, t, k, "rejections")?,
            fevals: rd.count(m, t, k, "fevals")?,
            jevals: rd.count(m, t, k, "jevals")?,
            wall_s: rd.number(m, t, k, "wall_s")?,
        });
    }

    let terminal_obj = s
        .get("terminal")
        .ok_or_else(|| rd.err(TOPIC_SUMMARY, 0, "field terminal is missing"))?;
    let mut terminal = Vec::with_capacity(constraint_names.len());
    for name in constraint_names {
        let value = rd.number(terminal_obj, TOPIC_SUMMARY, 0, &name)?;
        terminal.push(Named { name, value });
    }
    let t = TOPIC_SUMMARY;
    let summary = Summary {
        source: s
            .get("source")
            .and_then(Value::as_str)
            .ok_or_else(|| rd.err(t, 0, "field source is missing or not a string"))?
            .to_string(),
        converged: s
            .get("converged")
            .and_then(Value::as_bool)
            .ok_or_else(|| rd.err(t, 0, "field converged is missing or not a boolean"))?,
        iterations: rd.count(s, t, 0, "iterations")?,
        wall_s: rd.number(s, t, 0, "wall_s")?,
        cost: rd.number(s, t, 0, "cost")?,
        final_time_s: rd.number(s, t, 0, "final_time_s")?,
        violation: rd.number(s, t, 0, "violation")?,
        optimality: rd.number(s, t, 0, "optimality")?,
        terminal,
        multipliers: rd.numbers(s, "multipliers")?,
        switch_times_s: rd.numbers(s, "switch_times_s")?,
        params: rd.numbers(s, "params")?,
        config: s.get("config").cloned().unwrap_or(Value::Null),
        extra: s
            .get("extra")
            .and_then(Value::as_object)
            .cloned()
            .unwrap_or_default(),
    };
    Ok(History {
        time_s,
        phase,
        states,
        derived,
        controls,
        costates,
        iterations,
        summary,
    })
}
