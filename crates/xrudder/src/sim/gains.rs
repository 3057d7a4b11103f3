//! The files of a [`GainSet`] (built from a scenario's designs by
//! [`crate::sim::controllers::gain_set`]): the binary `design --export` writes and
//! `simulate --gains` loads, its JSON twin for people, the `const` Rust source for firmware
//! that bakes the gains in, and the rows of `simulate --io-log`.

use xrudder_core::gains::walk::{Real, Shape, Visit, Walk};
use xrudder_core::gains::{ControllerKind, GainSet};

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
/// (every value exactly: the shortest decimal that reads back to the same double), for firmware that bakes the gains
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
         // Every value is the shortest decimal that reads back to the designed double (exact).\n\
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
    /// The shortest decimal that parses back to the same double (rustc rounds float
    /// literals correctly), or the infinity constants.
    fn real_literal(x: f64) -> String {
        if x == f64::INFINITY {
            "f64::INFINITY".into()
        } else if x == f64::NEG_INFINITY {
            "f64::NEG_INFINITY".into()
        } else {
            format!("{x:?}")
        }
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
            "xrudder_core::nalgebra::SMatrix::<f64, {rows}, {cols}>::from_array_storage(xrudder_core::nalgebra::ArrayStorage([{}])),\n",
            columns.join(", ")
        ));
    }
}

/// The largest gains file read, bytes (a real one is a few kilobytes).
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// Read and check a gains file; its errors name the file and what is wrong (`header` for
/// the frame: magic, version, length, fin count, checksum; `Struct.field` for a value).
pub fn load(path: &std::path::Path) -> crate::Result<GainSet> {
    use crate::InputError;
    use std::io::Read;
    let io = |error| InputError::Io {
        file: path.to_path_buf(),
        error,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(InputError::invalid(
            path,
            "header",
            format!("over {MAX_FILE_BYTES} bytes: not a gains file"),
        )
        .into());
    }
    from_bytes(&bytes, path)
}

/// Check the bytes of a gains file (as [`load`] does after reading it); errors name `path`
/// (the file the bytes came from, or a label for bytes from elsewhere) and the key.
pub fn from_bytes(bytes: &[u8], path: &std::path::Path) -> crate::Result<GainSet> {
    use crate::InputError;
    use xrudder_core::gains::LoadError;
    GainSet::from_bytes(bytes).map_err(|e| {
        let key = match e {
            LoadError::NonFinite { structure, field } | LoadError::Invalid { structure, field } => {
                let s = structure.rsplit("::").next().unwrap_or(structure);
                if field.is_empty() {
                    s.to_string()
                } else {
                    format!("{s}.{field}")
                }
            }
            _ => "header".to_string(),
        };
        InputError::invalid(path, key, format!("gains refused (code {}): {e}", e.code())).into()
    })
}

/// The header of `simulate --io-log`'s CSV (one row per autopilot call; see
/// [`io_row`]).
pub const IO_COLUMNS: &str = "time_s,call,w_mps,q_radps,theta_rad,depth_m,v_mps,r_radps,psi_rad,p_radps,phi_rad,depth_cmd_m,heading_cmd_rad,fin1_meas_rad,fin2_meas_rad,fin3_meas_rad,fin4_meas_rad,health1,health2,health3,health4,health_value1,health_value2,health_value3,health_value4,fin1_cmd_rad,fin2_cmd_rad,fin3_cmd_rad,fin4_cmd_rad,measurement_rejected";

/// One row of the I/O log: every number in the shortest form that reads back to the same
/// double; health as a code (0 healthy, 1 stuck, 2 floating, 3 degraded) and its value
/// (the stuck angle, rad, or the effectiveness factor; 0 otherwise).
pub fn io_row(r: &crate::sim::runner::CallRecord) -> String {
    use std::fmt::Write;
    use xrudder_core::allocation::FinHealth;
    let mut s = String::with_capacity(480);
    let m = &r.measurement;
    let _ = write!(s, "{},{}", r.time_s, r.call);
    for x in m
        .vertical
        .iter()
        .chain(m.horizontal.iter())
        .chain(m.roll.iter())
    {
        let _ = write!(s, ",{x}");
    }
    let _ = write!(s, ",{},{}", r.reference.depth_m, r.reference.heading_rad);
    for x in &r.fins_measured_rad {
        let _ = write!(s, ",{x}");
    }
    let code = |h: &FinHealth| match h {
        FinHealth::Healthy => (0, 0.0),
        FinHealth::Stuck(a) => (1, *a),
        FinHealth::Floating => (2, 0.0),
        FinHealth::Degraded(f) => (3, *f),
    };
    for h in &r.health {
        let _ = write!(s, ",{}", code(h).0);
    }
    for h in &r.health {
        let _ = write!(s, ",{}", code(h).1);
    }
    for x in &r.fins_rad {
        let _ = write!(s, ",{x}");
    }
    let _ = write!(s, ",{}", u8::from(r.measurement_rejected));
    s
}
