//! A scenario's designs as the core's [`GainSet`]: what `design --export` writes and what
//! every simulated autopilot is built from (so a vehicle loading the file flies the
//! autopilot the simulator flew), with its two text forms: a JSON twin for people and a
//! `const` Rust source for firmware that bakes the gains in.

use xrudder_core::autopilot::MeasurementLimits;
use xrudder_core::gains::walk::{Real, Shape, Visit, Walk};
use xrudder_core::gains::{
    AllocationSettings, ControllerKind, DetectorSettings, GainSet, PlanePair, ShapingSettings,
};
use xrudder_core::guidance::reference::ReferenceConfig;

use crate::design::lqr::LqrDesign;
use crate::sim::controllers::{ControllerDesigns, Design};
use crate::sim::runner::envelope_limits;
use crate::sim::scenario::Scenario;

/// The gain set of the LQR every controller builds on, with the scenario's allocation,
/// shaping, feedforward, line of sight, envelope and the default measurement limits; the
/// other controllers are added by [`add_design`].
pub fn base(scn: &Scenario, lqr: &LqrDesign) -> GainSet {
    let alloc = scn.vehicle.allocator();
    let a = &scn.allocation;
    let env = &scn.vehicle.envelope;
    let model = |omega: f64, rate: f64, accel: f64| ReferenceConfig {
        omega_radps: omega,
        zeta: 1.0,
        rate_max: rate,
        accel_max: accel,
        angle: false,
    };
    let shaping = scn.guidance.limits.map(|l| ShapingSettings {
        depth: model(
            l.depth_omega_radps,
            l.depth_rate_max_mps,
            l.depth_accel_max_mps2,
        ),
        heading: model(
            l.heading_omega_radps,
            l.heading_rate_max_radps,
            l.heading_accel_max_radps2,
        ),
        speed_mps: scn.vehicle.design_speed_mps,
        depth_range_m: (env.depth_min_m, env.depth_max_m()),
    });
    // The model feedforward (with shaping and `guidance.feedforward`): the linear maps of
    // the LQR's plane models, and those fitted through the vehicle's steady turn and dive
    // (the shaping's open-loop runs), the laws' internal linear models told the linear
    // map's part (`PlaneFeedforward::model_input`). The LQR, MRAC, PID and SMC fly the
    // fitted map, L1AC the linear one (`GainSet`'s autopilot builders choose). Measured on the paper
    // vehicle's and REMUS 100's 90° turns (the fault grid's, unfaulted): L1AC ∫|e_ψ| 34–35
    // deg·s with the linear map, 60–61 with the fitted one; MRAC 23–28 with the fitted one,
    // 25–34 with the linear one, and with the linear one it overshot `paper-heading`'s 60°
    // by 7.3° (0 fitted).
    let limits = scn.guidance.limits.filter(|_| scn.guidance.feedforward);
    let linear = limits.and(crate::design::lqr::feedforward(lqr));
    let fitted = match (limits, linear) {
        (Some(l), Some(mut ff)) => {
            if let Some(t) = l.steady_turn {
                ff = ff.with_steady_turn(t.rate, t.velocity_mps, t.deflection_rad);
            }
            if let Some(d) = l.steady_dive {
                ff = ff.with_steady_dive(d.rate, d.velocity_mps, d.pitch_rad, d.deflection_rad);
            }
            Some(ff)
        }
        _ => None,
    };
    GainSet {
        control_period_s: scn.timing.control_dt_s,
        lqr_vertical: lqr.vertical_gains(),
        lqr_horizontal: lqr.horizontal_gains(),
        lqr_roll: lqr.roll_gains(),
        l1: None,
        mrac: None,
        pid: None,
        smc: None,
        allocation: AllocationSettings {
            effectiveness: *alloc.effectiveness(),
            fin_max_rad: alloc.fin_max(),
            method: a.method,
            saturation: a.saturation,
            priority: a.priority,
            weights: a.weights,
            rate_max_radps: a.rate_limited.then_some(scn.vehicle.fins.rate_max_radps),
            detector: scn.detection.as_ref().map(|d| DetectorSettings {
                threshold_rad: d.threshold_rad,
                still_rad: d.still_rad,
                persistence_s: d.persistence_s,
            }),
        },
        shaping,
        feedforward_linear: linear,
        feedforward_fitted: fitted,
        los: scn.guidance.los,
        envelope: envelope_limits(scn),
        limits: MeasurementLimits::default(),
    }
}

/// Add the plane gains of `design` (the LQR's are in [`base`] already).
pub fn add_design(g: &mut GainSet, design: Design<'_>) {
    match design {
        Design::Lqr(_) => {}
        Design::L1ac(lqr, l1) => {
            g.l1 = Some(PlanePair {
                vertical: l1.0.gains::<4>(&lqr.vertical),
                horizontal: l1.1.gains::<3>(&lqr.horizontal),
            })
        }
        Design::Mrac(lqr, m) => {
            g.mrac = Some(PlanePair {
                vertical: m.0.gains::<4>(&lqr.vertical),
                horizontal: m.1.gains::<3>(&lqr.horizontal),
            })
        }
        Design::Pid(lqr, p) => {
            g.pid = Some(PlanePair {
                vertical: p.0.gains::<4>(&lqr.vertical),
                horizontal: p.1.gains::<3>(&lqr.horizontal),
            })
        }
        Design::Smc(lqr, s) => {
            g.smc = Some(PlanePair {
                vertical: s.0.gains::<4>(&lqr.vertical),
                horizontal: s.1.gains::<3>(&lqr.horizontal),
            })
        }
    }
}

/// The gain set of one controller's design.
pub fn of_design(scn: &Scenario, design: Design<'_>) -> GainSet {
    let lqr = match design {
        Design::Lqr(l)
        | Design::L1ac(l, _)
        | Design::Mrac(l, _)
        | Design::Pid(l, _)
        | Design::Smc(l, _) => l,
    };
    let mut g = base(scn, lqr);
    add_design(&mut g, design);
    g
}

/// Every designed controller of `designs` in one set, with the reasons of the refused
/// ones; `Err` with the reason if the LQR (which all build on) was refused.
pub fn of_designs(
    scn: &Scenario,
    designs: &ControllerDesigns,
) -> std::result::Result<(GainSet, Vec<(ControllerKind, String)>), String> {
    let lqr = match designs.get(ControllerKind::Lqr) {
        Ok(Design::Lqr(l)) => l,
        Ok(_) => unreachable!("the LQR's design is Design::Lqr"),
        Err(why) => return Err(why.to_string()),
    };
    let mut g = base(scn, lqr);
    let mut refused = Vec::new();
    for kind in ControllerKind::ALL {
        match designs.get(kind) {
            Ok(d) => add_design(&mut g, d),
            Err(why) => refused.push((kind, why.to_string())),
        }
    }
    Ok((g, refused))
}

/// The binary form of `g` ([`xrudder_core::gains::codec`]).
pub fn to_bytes(g: &GainSet) -> Vec<u8> {
    let mut out = vec![0u8; g.encoded_len()];
    let n = g
        .encode(&mut out)
        .expect("a buffer of encoded_len bytes holds the encoding");
    out.truncate(n);
    out
}

/// The JSON twin: the same fields, nested as the structs are (matrices as lists of rows,
/// enums by variant name, absent options as `null`), with the format version and the
/// binary's CRC-32 so the two can be matched.
pub fn to_json(g: &GainSet) -> serde_json::Value {
    let mut v = JsonVisit { stack: Vec::new() };
    v.stack
        .push((String::new(), Node::Object(serde_json::Map::new())));
    let mut copy = *g;
    copy.walk("gains", &mut v);
    let (_, root) = v.stack.pop().expect("the root");
    let mut top = serde_json::Map::new();
    top.insert(
        "format_version".into(),
        xrudder_core::gains::FORMAT_VERSION.into(),
    );
    let bytes = to_bytes(g);
    let crc = u32::from_le_bytes(bytes[bytes.len() - 4..].try_into().expect("4 bytes"));
    top.insert("crc32".into(), format!("{crc:08x}").into());
    top.insert(
        "controllers".into(),
        ControllerKind::ALL
            .iter()
            .filter(|k| g.has(**k))
            .map(|k| serde_json::Value::from(k.name()))
            .collect::<Vec<_>>()
            .into(),
    );
    if let Node::Object(mut m) = root {
        if let Some(gains) = m.remove("gains") {
            top.insert("gains".into(), gains);
        }
    }
    serde_json::Value::Object(top)
}

enum Node {
    Object(serde_json::Map<String, serde_json::Value>),
    List(Vec<serde_json::Value>),
    Some,
}

struct JsonVisit {
    stack: Vec<(String, Node)>,
}

impl JsonVisit {
    fn put(&mut self, field: &str, value: serde_json::Value) {
        let Some((_, top)) = self.stack.last_mut() else {
            return;
        };
        match top {
            Node::Object(m) => {
                m.insert(field.to_string(), value);
            }
            Node::List(l) => l.push(value),
            Node::Some => {
                // The value of an option: replaces the marker, closed by option_end.
                let (name, _) = self.stack.pop().expect("the option");
                self.stack.push((name, Node::List(vec![value])));
            }
        }
    }
}

fn number(x: f64) -> serde_json::Value {
    // ±∞ (an absent limit) has no JSON number: written as a string.
    serde_json::Number::from_f64(x)
        .map(serde_json::Value::Number)
        .unwrap_or_else(|| serde_json::Value::String(format!("{x}")))
}

impl Visit for JsonVisit {
    fn begin(&mut self, field: &'static str, shape: Shape) {
        let node = match shape {
            Shape::Struct(_) => Node::Object(serde_json::Map::new()),
            Shape::Tuple | Shape::Array => Node::List(Vec::new()),
        };
        self.stack.push((field.to_string(), node));
    }
    fn end(&mut self) {
        let Some((name, node)) = self.stack.pop() else {
            return;
        };
        let value = match node {
            Node::Object(m) => serde_json::Value::Object(m),
            Node::List(l) => serde_json::Value::Array(l),
            Node::Some => serde_json::Value::Null,
        };
        self.put(&name, value);
    }
    fn real(&mut self, field: &'static str, x: &mut f64, _range: Real) {
        self.put(field, number(*x));
    }
    fn count(&mut self, field: &'static str, x: &mut u32) {
        self.put(field, (*x).into());
    }
    fn index(&mut self, field: &'static str, x: &mut usize, _bound: usize) {
        self.put(field, (*x).into());
    }
    fn flag(&mut self, field: &'static str, x: &mut bool) {
        self.put(field, (*x).into());
    }
    fn choice(&mut self, field: &'static str, x: &mut usize, variants: &'static [&'static str]) {
        let name = variants[*x].rsplit("::").next().unwrap_or(variants[*x]);
        self.put(field, name.into());
    }
    fn option(&mut self, field: &'static str, present: &mut bool) {
        if *present {
            self.stack.push((field.to_string(), Node::Some));
        } else {
            self.put(field, serde_json::Value::Null);
        }
    }
    fn option_end(&mut self, present: bool) {
        if !present {
            return;
        }
        if let Some((name, node)) = self.stack.pop() {
            let value = match node {
                Node::List(mut l) if l.len() == 1 => l.pop().unwrap_or_default(),
                _ => serde_json::Value::Null,
            };
            self.put(&name, value);
        }
    }
    fn matrix(&mut self, field: &'static str, rows: usize, cols: usize, data: &mut [f64]) {
        // Rows of the matrix (a vector is a plain list).
        let value = if cols == 1 {
            data.iter().map(|x| number(*x)).collect::<Vec<_>>().into()
        } else {
            (0..rows)
                .map(|r| {
                    (0..cols)
                        .map(|c| number(data[c * rows + r]))
                        .collect::<Vec<_>>()
                        .into()
                })
                .collect::<Vec<serde_json::Value>>()
                .into()
        };
        self.put(field, value);
    }
}

/// A Rust source file defining `pub const GAINS: xrudder_core::gains::GainSet` as a literal
/// (every value exactly, as `f64::from_bits` of its bits), for firmware that bakes the gains
/// in: `include!` it, or add it as a module, in a crate that depends on `xrudder-core`.
pub fn to_rust(g: &GainSet, source: &str) -> String {
    let mut v = RustVisit {
        out: String::new(),
        depth: 0,
        closers: Vec::new(),
    };
    let mut copy = *g;
    copy.walk("", &mut v);
    let controllers: Vec<&str> = ControllerKind::ALL
        .iter()
        .filter(|k| g.has(**k))
        .map(|k| k.name())
        .collect();
    format!(
        "// Generated by `xrudder design --emit rust` from {source}; do not edit.\n\
         // Gains format version {}; controllers: {}.\n\
         // Every value is `f64::from_bits` of the designed value's bits (exact).\n\
         #[allow(clippy::all, clippy::unreadable_literal, clippy::excessive_precision)]\n\
         pub const GAINS: xrudder_core::gains::GainSet = {};\n",
        xrudder_core::gains::FORMAT_VERSION,
        controllers.join(", "),
        v.out.trim_end_matches(",\n").trim_start()
    )
}

struct RustVisit {
    out: String,
    depth: usize,
    /// The closing brackets of the open compound values.
    closers: Vec<char>,
}

impl RustVisit {
    fn indent(&mut self) {
        for _ in 0..self.depth {
            self.out.push_str("    ");
        }
    }
    fn lead(&mut self, field: &str) {
        self.indent();
        if !field.is_empty() {
            self.out.push_str(field);
            self.out.push_str(": ");
        }
    }
    fn real_literal(x: f64) -> String {
        format!("f64::from_bits(0x{:016x})", x.to_bits())
    }
}

impl Visit for RustVisit {
    fn begin(&mut self, field: &'static str, shape: Shape) {
        self.lead(field);
        match shape {
            Shape::Struct(path) => {
                self.out.push_str(path);
                self.out.push_str(" {\n");
                self.closers.push('}');
            }
            Shape::Tuple => {
                self.out.push_str("(\n");
                self.closers.push(')');
            }
            Shape::Array => {
                self.out.push_str("[\n");
                self.closers.push(']');
            }
        }
        self.depth += 1;
    }
    fn end(&mut self) {
        self.depth -= 1;
        self.indent();
        let closer = self.closers.pop().unwrap_or('}');
        self.out.push(closer);
        self.out.push_str(",\n");
    }
    fn real(&mut self, field: &'static str, x: &mut f64, _range: Real) {
        self.lead(field);
        let lit = Self::real_literal(*x);
        self.out.push_str(&lit);
        self.out.push_str(",\n");
    }
    fn count(&mut self, field: &'static str, x: &mut u32) {
        self.lead(field);
        self.out.push_str(&format!("{x},\n"));
    }
    fn index(&mut self, field: &'static str, x: &mut usize, _bound: usize) {
        self.lead(field);
        self.out.push_str(&format!("{x},\n"));
    }
    fn flag(&mut self, field: &'static str, x: &mut bool) {
        self.lead(field);
        self.out.push_str(&format!("{x},\n"));
    }
    fn choice(&mut self, field: &'static str, x: &mut usize, variants: &'static [&'static str]) {
        self.lead(field);
        self.out.push_str(variants[*x]);
        self.out.push_str(",\n");
    }
    fn option(&mut self, field: &'static str, present: &mut bool) {
        self.lead(field);
        if *present {
            self.out.push_str("Some(\n");
            self.depth += 1;
        } else {
            self.out.push_str("None,\n");
        }
    }
    fn option_end(&mut self, present: bool) {
        if present {
            self.depth -= 1;
            self.indent();
            self.out.push_str("),\n");
        }
    }
    fn matrix(&mut self, field: &'static str, rows: usize, cols: usize, data: &mut [f64]) {
        self.lead(field);
        // Column-major storage, as nalgebra's ArrayStorage([[T; R]; C]).
        let columns: Vec<String> = (0..cols)
            .map(|c| {
                let col: Vec<String> = (0..rows)
                    .map(|r| Self::real_literal(data[c * rows + r]))
                    .collect();
                format!("[{}]", col.join(", "))
            })
            .collect();
        self.out.push_str(&format!(
            "nalgebra::SMatrix::<f64, {rows}, {cols}>::from_array_storage(nalgebra::ArrayStorage([{}])),\n",
            columns.join(", ")
        ));
    }
}
