//! The autopilot bridge fed recorded messages, without a socket: a test peer records the
//! f32 fields it sent (one row per controller call) and the replay gives the commands the
//! bridge must have answered, computed by the same [`crate::autopilot::Bridge`].
//!
//! Row format (whitespace or commas; `#` starts a comment line): `time_ms roll pitch yaw
//! rollspeed pitchspeed yawspeed x y z vx vy vz depth_sp yaw_sp`, the ATTITUDE,
//! LOCAL_POSITION_NED and SET_POSITION_TARGET_LOCAL_NED fields in their units (rad, rad/s,
//! m, m/s; NED), each parsed as f32 (so a value written with enough digits is the f32 that
//! was sent). The output has one line per row: `time_ms` and the four controls as the
//! decimal `u32` bits of their f32 (exact to compare).

use mavlink::dialects::common::*;

use crate::autopilot::{Bridge, Controller};
use crate::link::Counts;
use crate::sil::setpoint_message;

/// A replay file's row that does not parse.
#[derive(Debug, thiserror::Error)]
#[error("replay line {line}: {what}")]
pub struct ReplayError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub what: String,
}

/// The fields of one row.
pub const FIELDS: usize = 15;

/// Parse the rows of a replay file.
pub fn parse(text: &str) -> Result<Vec<[f32; FIELDS]>, ReplayError> {
    let mut rows = Vec::new();
    for (i, l) in text.lines().enumerate() {
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let v: Vec<&str> = l
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .collect();
        if v.len() != FIELDS {
            return Err(ReplayError {
                line: i + 1,
                what: format!("{} fields, expected {FIELDS}", v.len()),
            });
        }
        let mut row = [0f32; FIELDS];
        for (k, s) in v.iter().enumerate() {
            row[k] = s.parse::<f32>().map_err(|_| ReplayError {
                line: i + 1,
                what: format!("field {} ({s:?}) is not a number", k + 1),
            })?;
        }
        if row[0] < 0.0 || row[0] > u32::MAX as f32 || row[0].fract() != 0.0 {
            return Err(ReplayError {
                line: i + 1,
                what: "time_ms is not a whole number of ms".to_string(),
            });
        }
        rows.push(row);
    }
    Ok(rows)
}

/// The commands the bridge answers to each row (time, controls); rows the bridge does not
/// answer (an old time stamp) are left out.
pub fn replay(ctrl: Controller, rows: &[[f32; FIELDS]]) -> Vec<(u32, [f32; 4])> {
    let mut b = Bridge::new(ctrl);
    let limit = b.fin_limit_rad();
    let mut counts = Counts::default();
    let mut out = Vec::with_capacity(rows.len());
    for r in rows {
        let t = r[0] as u32;
        let msgs = [
            setpoint_message(t, f64::from(r[13]), f64::from(r[14])),
            MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: t,
                roll: r[1],
                pitch: r[2],
                yaw: r[3],
                rollspeed: r[4],
                pitchspeed: r[5],
                yawspeed: r[6],
            }),
            MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: t,
                x: r[7],
                y: r[8],
                z: r[9],
                vx: r[10],
                vy: r[11],
                vz: r[12],
            }),
        ];
        for m in &msgs {
            if let Some((t_ms, _, o)) = b.take(m, &mut counts) {
                let c = crate::autopilot::controls(&o.fins_rad, limit);
                out.push((t_ms, [c[0], c[1], c[2], c[3]]));
            }
        }
    }
    out
}
