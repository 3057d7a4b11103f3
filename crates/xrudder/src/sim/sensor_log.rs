//! The sensor log (`simulate --sensor-log`): what a vehicle's own logger records, one row per
//! autopilot call: the sensors' raw readings (a cell only when its channel sampled at that
//! call, blank otherwise: the channels run at their own rates) and the fin commands. No true
//! state is in it: it is the input `xrudder identify` fits a vehicle to (docs/identification.md).

use crate::navigation::sensors::Readings;
use crate::sim::runner::CallRecord;

/// The sensor log's header: time, the ten measured channels, the four fin commands; angles in
/// degrees, the heading wrapped to (−180°, 180°] as the compass gives it.
pub const SENSOR_COLUMNS: &str = "time_s,depth_m,roll_deg,pitch_deg,heading_deg,\
roll_rate_dps,pitch_rate_dps,yaw_rate_dps,surge_mps,sway_mps,heave_mps,\
fin1_cmd_deg,fin2_cmd_deg,fin3_cmd_deg,fin4_cmd_deg";

/// The sensor-log row of an autopilot call (`None` readings, perfect sensing: every reading
/// cell blank).
pub fn sensor_row(r: &CallRecord) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(200);
    let _ = write!(s, "{}", r.time_s);
    let none = Readings::default();
    let rd = r.readings.as_ref().unwrap_or(&none);
    let deg = f64::to_degrees;
    let mut cell = |v: Option<f64>| {
        s.push(',');
        if let Some(v) = v {
            let _ = write!(s, "{v}");
        }
    };
    cell(rd.depth_m);
    cell(rd.roll_pitch_rad.map(|a| deg(a[0])));
    cell(rd.roll_pitch_rad.map(|a| deg(a[1])));
    cell(rd.heading_rad.map(deg));
    for i in 0..3 {
        cell(rd.rates_radps.map(|a| deg(a[i])));
    }
    for i in 0..3 {
        cell(rd.velocity_mps.map(|a| a[i]));
    }
    for f in &r.fins_rad {
        cell(Some(deg(*f)));
    }
    s
}
