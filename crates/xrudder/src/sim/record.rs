//! One typed log row per control step, and the column list derived from it.
//!
//! [`Record`] has one named field per base CSV column; the field's name *is* the column's
//! name, so the struct, the column order, the CSV header and the typed [`Series`] accessors
//! all come from the single list in the `record!` invocation below. A controller adds its
//! own columns after these through [`ControllerColumns`].

/// How a record field is written to the log: every column is an f64 in the log.
pub trait LogValue: Copy {
    /// The logged value.
    fn to_log(self) -> f64;
    /// The field value back from a logged value (exact for values [`to_log`] gives).
    ///
    /// [`to_log`]: LogValue::to_log
    fn from_log(v: f64) -> Self;
}

impl LogValue for f64 {
    #[inline]
    fn to_log(self) -> f64 {
        self
    }
    #[inline]
    fn from_log(v: f64) -> Self {
        v
    }
}

/// A flag: 1 or 0.
impl LogValue for bool {
    #[inline]
    fn to_log(self) -> f64 {
        f64::from(u8::from(self))
    }
    #[inline]
    fn from_log(v: f64) -> Self {
        v != 0.0
    }
}

/// A count.
impl LogValue for usize {
    #[inline]
    fn to_log(self) -> f64 {
        self as f64
    }
    #[inline]
    fn from_log(v: f64) -> Self {
        v as usize
    }
}

/// One base column: its name, its value in a record, its series in a log.
#[derive(Clone, Copy)]
pub struct Column {
    /// The CSV header name (the [`Record`] field's name).
    pub name: &'static str,
    /// The logged value of this column in a record.
    pub value: fn(&Record) -> f64,
    /// The column's values in a [`Series`].
    pub series: fn(&Series) -> &[f64],
}

impl std::fmt::Debug for Column {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Column").field("name", &self.name).finish()
    }
}

/// Defines [`Record`], [`Series`], [`COLUMNS`] and [`N_COLUMNS`] from one list of
/// `doc, field: type` entries (the field name is the column name).
macro_rules! record {
    ($( $(#[doc = $doc:literal])+ $field:ident : $ty:ty, )+) => {
        /// One log row: the state of the run at a control step, in logged units (degrees,
        /// m, m/s, s). Field names are the CSV column names; docs/scenarios.md describes
        /// each.
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct Record {
            $( $(#[doc = $doc])+ pub $field: $ty, )+
        }

        /// The base columns of a log, one series per [`Record`] field, chosen by the field
        /// (a method of the same name), not by a string.
        #[derive(Debug, Clone, PartialEq, Default)]
        pub struct Series {
            len: usize,
            $( $field: Vec<f64>, )+
        }

        impl Series {
            $(
                $(#[doc = $doc])+
                #[inline]
                pub fn $field(&self) -> &[f64] {
                    &self.$field
                }
            )+

            /// Append a record.
            pub fn push(&mut self, r: &Record) {
                $( self.$field.push(LogValue::to_log(r.$field)); )+
                self.len += 1;
            }

            /// Room for `rows` more rows.
            pub fn reserve(&mut self, rows: usize) {
                $( self.$field.reserve(rows); )+
            }

            /// Row `i` as a record.
            pub fn record(&self, i: usize) -> Record {
                Record {
                    $( $field: LogValue::from_log(self.$field[i]), )+
                }
            }
        }

        /// The base columns, in CSV order.
        pub const COLUMNS: [Column; N_COLUMNS] = [
            $(
                Column {
                    name: stringify!($field),
                    value: |r: &Record| LogValue::to_log(r.$field),
                    series: Series::$field,
                },
            )+
        ];

        impl Record {
            /// A record from its logged values in column order (the inverse of
            /// [`Record::to_logged`] for the values it gives).
            pub fn from_logged(v: &[f64; N_COLUMNS]) -> Record {
                let mut it = v.iter().copied();
                // Struct-expression fields are evaluated in the order written: column order.
                Record {
                    $( $field: LogValue::from_log(it.next().unwrap_or(f64::NAN)), )+
                }
            }

            /// The logged values in column order.
            pub fn to_logged(&self) -> [f64; N_COLUMNS] {
                [ $( LogValue::to_log(self.$field), )+ ]
            }
        }

        /// Number of base columns.
        pub const N_COLUMNS: usize = [$(stringify!($field)),+].len();
    };
}

record! {
    /// Time t = k·control_dt_s, s.
    time_s: f64,
    /// North position, m.
    x_m: f64,
    /// East position, m.
    y_m: f64,
    /// Depth z (positive down), m.
    depth_m: f64,
    /// Roll φ, deg.
    roll_deg: f64,
    /// Pitch θ (nose up positive), deg.
    pitch_deg: f64,
    /// Heading ψ as integrated (not wrapped), deg.
    heading_deg: f64,
    /// Surge u (over ground), m/s.
    surge_mps: f64,
    /// Sway v (over ground), m/s.
    sway_mps: f64,
    /// Heave w (over ground), m/s.
    heave_mps: f64,
    /// Roll rate p, deg/s.
    roll_rate_dps: f64,
    /// Pitch rate q, deg/s.
    pitch_rate_dps: f64,
    /// Yaw rate r, deg/s.
    yaw_rate_dps: f64,
    /// √(u² + v² + w²) (over ground), m/s.
    speed_mps: f64,
    /// Depth command in force at t, m.
    depth_cmd_m: f64,
    /// Heading command in force at t, as written in the scenario, deg.
    heading_cmd_deg: f64,
    /// The depth reference the depth law follows (the shaped command; the command itself
    /// without shaping), m.
    depth_ref_m: f64,
    /// The heading reference the heading law follows (the shaped command, continuous; the
    /// command itself without shaping), deg.
    heading_ref_deg: f64,
    /// Cross-track error of a mission (positive to starboard of the leg; 0 without one), m.
    cross_track_m: f64,
    /// The waypoint a mission is heading for, counted from 1 as in the file (0 without a
    /// mission).
    waypoint: usize,
    /// The envelope criteria violated at t, a bit set (docs/guidance.md; 0: none).
    envelope_flags: usize,
    /// Virtual stern-plane demand before allocation, deg.
    delta_s_deg: f64,
    /// Virtual rudder demand before allocation, deg.
    delta_r_deg: f64,
    /// Virtual roll demand before allocation, deg.
    delta_p_deg: f64,
    /// Stern-plane demand the allocation could not deliver, deg.
    undelivered_s_deg: f64,
    /// Rudder demand the allocation could not deliver, deg.
    undelivered_r_deg: f64,
    /// Commanded angle of fin 1, deg.
    fin1_deg: f64,
    /// Commanded angle of fin 2, deg.
    fin2_deg: f64,
    /// Commanded angle of fin 3, deg.
    fin3_deg: f64,
    /// Commanded angle of fin 4, deg.
    fin4_deg: f64,
    /// Actual angle of fin 1 (actuator state), deg.
    fin1_actual_deg: f64,
    /// Actual angle of fin 2, deg.
    fin2_actual_deg: f64,
    /// Actual angle of fin 3, deg.
    fin3_actual_deg: f64,
    /// Actual angle of fin 4, deg.
    fin4_actual_deg: f64,
    /// The allocation or any plane law saturated (logged 0/1).
    saturated: bool,
    /// A plane law or the allocator rejected a non-finite input (logged 0/1).
    input_rejected: bool,
    /// Fins the allocator treats as failed.
    fins_failed_known: usize,
    /// Current at the vehicle's depth, north, m/s.
    current_n_mps: f64,
    /// Current at the vehicle's depth, east, m/s.
    current_e_mps: f64,
    /// Wave orbital velocity at the vehicle, north, m/s.
    wave_n_mps: f64,
    /// Wave orbital velocity at the vehicle, east, m/s.
    wave_e_mps: f64,
    /// Wave orbital velocity at the vehicle, down, m/s.
    wave_d_mps: f64,
    /// Surface elevation above the vehicle (positive up), m.
    wave_elevation_m: f64,
    /// Depth given to the controllers (estimate or truth), m.
    depth_est_m: f64,
    /// Pitch given to the controllers, deg.
    pitch_est_deg: f64,
    /// Heading given to the controllers, deg.
    heading_est_deg: f64,
    /// Roll given to the controllers, deg.
    roll_est_deg: f64,
    /// Heave given to the controllers, m/s.
    heave_est_mps: f64,
    /// Sway given to the controllers, m/s.
    sway_est_mps: f64,
    /// Pitch rate given to the controllers, deg/s.
    pitch_rate_est_dps: f64,
    /// Yaw rate given to the controllers, deg/s.
    yaw_rate_est_dps: f64,
}

impl Series {
    /// Number of rows.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no rows.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The four commanded fin angles, deg.
    pub fn fin_deg(&self) -> [&[f64]; 4] {
        [
            self.fin1_deg(),
            self.fin2_deg(),
            self.fin3_deg(),
            self.fin4_deg(),
        ]
    }

    /// The series of the base column `name`, if there is one.
    pub fn by_name(&self, name: &str) -> Option<&[f64]> {
        COLUMNS
            .iter()
            .find(|c| c.name == name)
            .map(|c| (c.series)(self))
    }
}

impl Record {
    /// The four commanded fin angles, deg.
    pub fn fin_deg(&self) -> [f64; 4] {
        [self.fin1_deg, self.fin2_deg, self.fin3_deg, self.fin4_deg]
    }
}

/// A column a controller adds to the log after the [`Record`]'s: its name and how to read
/// its value from the controller after a step.
pub struct ExtraColumn<A> {
    /// The CSV header name, units in the name.
    pub name: &'static str,
    /// The value after the controller's last step.
    pub value: fn(&A) -> f64,
}

impl<A> Clone for ExtraColumn<A> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<A> Copy for ExtraColumn<A> {}

impl<A> std::fmt::Debug for ExtraColumn<A> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExtraColumn")
            .field("name", &self.name)
            .finish()
    }
}

/// The log columns a controller declares (σ̂, u1, u2, θ̂, …), after the base columns. Each
/// column is a name with its value getter, so names and values cannot disagree.
pub trait ControllerColumns: Sized + 'static {
    /// The controller's columns, in CSV order (empty for a plain LQR).
    const EXTRA: &'static [ExtraColumn<Self>];

    /// The names of [`EXTRA`](ControllerColumns::EXTRA).
    fn extra_names() -> Vec<&'static str> {
        Self::EXTRA.iter().map(|c| c.name).collect()
    }

    /// Replace `out` by the values of [`EXTRA`](ControllerColumns::EXTRA) now.
    fn extra_values(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend(Self::EXTRA.iter().map(|c| (c.value)(self)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_record_field_is_a_column_exactly_once_in_field_order() {
        // The Debug form lists the struct's fields in declaration order.
        let dbg = format!("{:?}", Record::default());
        let body = dbg
            .trim_start_matches("Record {")
            .trim_end_matches('}')
            .trim();
        let fields: Vec<&str> = body
            .split(", ")
            .map(|kv| kv.split(':').next().unwrap().trim())
            .collect();
        let names: Vec<&str> = COLUMNS.iter().map(|c| c.name).collect();
        assert_eq!(fields, names);
        assert_eq!(names.len(), N_COLUMNS);
        let mut sorted = names.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), N_COLUMNS, "a column name appears twice");
    }

    #[test]
    fn each_column_reads_its_own_field_in_records_and_series() {
        let mut v = [0.0; N_COLUMNS];
        for (i, x) in v.iter_mut().enumerate() {
            *x = (i + 1) as f64;
        }
        let r = Record::from_logged(&v);
        let mut s = Series::default();
        s.push(&Record::default());
        s.push(&r);
        assert_eq!(s.len(), 2);
        for (i, c) in COLUMNS.iter().enumerate() {
            // Flags log as 1; every other column keeps its distinct number.
            let want = if matches!(c.name, "saturated" | "input_rejected") {
                1.0
            } else {
                v[i]
            };
            assert_eq!((c.value)(&r), want, "{}", c.name);
            assert_eq!((c.series)(&s), &[(c.value)(&Record::default()), want]);
            assert_eq!(s.by_name(c.name), Some((c.series)(&s)));
            assert_eq!(r.to_logged()[i], want);
        }
        assert_eq!(s.record(1), r);
        assert_eq!(r.fin_deg(), [27.0, 28.0, 29.0, 30.0]);
        assert_eq!(s.fin_deg()[3], s.fin4_deg());
        assert_eq!(s.by_name("no_such_column"), None);
    }
}
