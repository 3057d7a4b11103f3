//! How a run ends: a run that produces a non-finite value stops there, names the value and
//! keeps only finite rows; batch commands record refused designs and diverged runs as data.

mod common;

use xrudder::evaluate::compare::{compare, specs};
use xrudder::evaluate::montecarlo::monte_carlo;
use xrudder::sim::controllers::{simulate, ControllerDesigns, ControllerKind};
use xrudder::sim::runner::RunStatus;
use xrudder::sim::scenario::Scenario;

fn scenario(name: &str) -> Scenario {
    common::scenario(name, None)
}

/// Every logged value of a run, base and controller columns.
fn all_finite(run: &xrudder::sim::runner::Run) -> bool {
    run.log.to_csv().lines().skip(1).all(|l| {
        l.split(',')
            .all(|v| v.parse::<f64>().map_or(true, f64::is_finite))
    })
}

#[test]
fn the_shipped_runs_complete_and_count_their_saturated_steps() {
    let scn = scenario("paper-heading.toml");
    for kind in [
        ControllerKind::Lqr,
        ControllerKind::L1ac,
        ControllerKind::Mrac,
    ] {
        let r = simulate(&scn, kind).unwrap();
        assert_eq!(r.summary.status, RunStatus::Completed, "{}", kind.name());
        assert_eq!(r.summary.steps, r.log.len());
        let sat = r
            .log
            .series()
            .saturated()
            .iter()
            .filter(|v| **v != 0.0)
            .count();
        let rej = r
            .log
            .series()
            .input_rejected()
            .iter()
            .filter(|v| **v != 0.0)
            .count();
        assert_eq!(r.summary.saturated_steps, sat, "{}", kind.name());
        assert_eq!(r.summary.input_rejected_steps, rej, "{}", kind.name());
        let m = xrudder::evaluate::metrics::metrics(&r.log, None);
        assert_eq!(m.saturated_fraction, sat as f64 / r.log.len() as f64);
        assert_eq!(m.input_rejected_steps, rej as f64);
    }
    // A command beyond what the fins give saturates: the count is not trivially zero.
    // (A step: the shaped 1 m change no longer saturates with the dive's slower reference
    // and the model feedforward; measured max fin 11.8°.)
    let mut scn = scenario("paper-depth.toml");
    scn.weights.vertical.state_max[3] = 0.01;
    scn.guidance.shaping = false;
    scn.guidance.limits = None;
    let r = simulate(&scn, ControllerKind::Lqr).unwrap();
    assert!(r.summary.saturated_steps > 0, "{:?}", r.summary);
}

#[test]
fn an_overflowing_plant_stops_the_run_at_the_first_non_finite_state() {
    // A surge speed far outside any vehicle's (its square still finite, so the first row is
    // logged): the drag terms overflow while integrating the first period.
    let mut scn = scenario("paper-heading.toml");
    scn.initial.speed_mps = Some(1e150);
    let r = simulate(&scn, ControllerKind::Lqr).unwrap();
    match r.summary.status {
        RunStatus::Diverged {
            time_s,
            variable,
            cause,
        } => {
            assert!(time_s < scn.timing.duration_s, "stopped at {time_s}");
            assert!(cause.contains("integrating"), "{cause}");
            assert!(!r.log.is_empty(), "the rows before the divergence are kept");
            assert_eq!(r.summary.steps, r.log.len());
            assert!((r.summary.simulated_s - time_s + scn.timing.control_dt_s).abs() < 1e-9);
            // The variable is a CSV column the user can find.
            let header = r.log.to_csv().lines().next().unwrap().to_string();
            assert!(header.split(',').any(|c| c == variable), "{variable}");
        }
        s => panic!("expected a divergence, got {s:?}"),
    }
    assert!(r.summary.status.failed());
    assert!(r.log.len() < scn.timing.periods() + 1);
    assert!(all_finite(&r), "a non-finite value was logged");
    for v in [
        r.summary.final_depth_error_m,
        r.summary.final_heading_error_deg,
        r.summary.max_fin_deg,
        r.summary.simulated_s,
    ] {
        assert!(v.is_finite(), "{:?}", r.summary);
    }
}

#[test]
fn a_non_finite_controller_column_stops_the_run_and_names_the_column() {
    // The reproducer: a heading of 1e300 rad gives MRAC an infinite tracking error.
    let mut scn = scenario("paper-heading.toml");
    scn.initial.heading_rad = 1e300;
    let r = simulate(&scn, ControllerKind::Mrac).unwrap();
    let RunStatus::Diverged { variable, .. } = r.summary.status else {
        panic!("expected a divergence, got {:?}", r.summary.status);
    };
    assert!(all_finite(&r), "a non-finite value was logged");
    assert!(
        r.summary.status.to_string().contains(variable),
        "{}",
        r.summary.status
    );
}

#[test]
fn a_refused_design_fails_only_its_controller() {
    // The sampled-data L1 predictor needs Ts = T: refused at Ts = T/2, LQR and MRAC unaffected.
    let mut scn = scenario("paper-heading.toml");
    scn.timing = scn
        .timing
        .with_adaptation(scn.timing.control_dt_s / 2.0)
        .unwrap();
    scn.l1.ts_s = scn.timing.adapt_dt_s;
    scn.l1.predictor = xrudder::design::l1::Predictor::Sampled;
    let kinds = [
        ControllerKind::Lqr,
        ControllerKind::L1ac,
        ControllerKind::Mrac,
    ];
    let d = ControllerDesigns::new(&scn, &kinds);
    assert!(d.get(ControllerKind::Lqr).is_ok());
    assert!(d.get(ControllerKind::Mrac).is_ok());
    let why = d.get(ControllerKind::L1ac).unwrap_err();
    assert!(why.contains("sampled-data predictor"), "{why}");

    let cmp = compare(&scn, &specs(&kinds, &[])).unwrap();
    assert_eq!(cmp.runs.len(), 2);
    let failures = cmp.failures();
    assert_eq!(failures.len(), 1);
    assert_eq!(failures[0].0, "l1ac");
    let json = cmp.metrics_json();
    assert_eq!(json["l1ac"]["status"], "failed");
    let o = json["l1ac"].as_object().unwrap();
    assert!(o
        .iter()
        .filter(|(k, _)| *k != "status" && *k != "failure")
        .all(|(_, v)| v.is_null()));
    assert!(o["failure"].as_str().unwrap().contains("design refused"));
    assert_eq!(json["lqr"]["status"], "completed");
    assert!(json["lqr"]["failure"].is_null());
    let csv = cmp.metrics_csv();
    let l1_row = csv.lines().find(|l| l.starts_with("l1ac,")).unwrap();
    assert!(l1_row.contains(",failed,"), "{l1_row}");
    assert!(cmp.table().contains("FAILED l1ac: design refused"));

    let mc = monte_carlo(&scn, &kinds, 2, 7, 2).unwrap();
    assert_eq!(mc.cases.len(), 6);
    assert_eq!(mc.failed().count(), 2);
    assert!(mc.failed().all(|c| c.kind == ControllerKind::L1ac));
    let mcsv = mc.csv();
    assert_eq!(mcsv.lines().filter(|l| l.contains(",failed,")).count(), 2);
    assert_eq!(
        mcsv.lines().filter(|l| l.ends_with(",completed,")).count(),
        4
    );
    // Failed cases have no metric values and undefined metrics are empty cells: nothing
    // non-finite is written.
    assert!(!mcsv.contains("NaN") && !mcsv.contains("inf"), "{mcsv}");
    assert!(!csv.contains("NaN") && !csv.contains("inf"), "{csv}");
}

#[test]
fn a_diverged_run_in_a_comparison_is_a_failure_with_its_reason() {
    let mut scn = scenario("paper-heading.toml");
    scn.initial.speed_mps = Some(1e200);
    let cmp = compare(&scn, &specs(&[ControllerKind::Lqr], &[])).unwrap();
    let f = cmp.failures();
    assert_eq!(f.len(), 1);
    assert!(f[0].1.contains("diverged at t ="), "{}", f[0].1);
    let json = cmp.metrics_json();
    assert_eq!(json["lqr"]["status"], "failed");
    // Metrics of a run that did not happen are null, never a number; the envelope record
    // of the rows that did run is kept (how the run went before it diverged).
    let o = json["lqr"].as_object().unwrap();
    let envelope = [
        "lost_control",
        "envelope_violations",
        "tracking_degraded",
        "tracking_events",
    ];
    assert!(o
        .iter()
        .filter(|(k, _)| *k != "status" && *k != "failure" && !envelope.contains(&k.as_str()))
        .all(|(_, v)| v.is_null()));
    assert!(o["lost_control"].is_boolean() && o["envelope_violations"].is_array());
}
