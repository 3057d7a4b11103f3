//! Bad missions, guidance and envelopes (issue 12): each refusal exits 2 without a panic and
//! its message names the file and the key, as the bad-input contract of `bad_input.rs` asks.
//!
//! Each test copies the shipped `vehicles/` and `scenarios/` into its own temporary directory,
//! changes one thing by string replacement and runs the binary.

mod common;

use std::path::Path;
use std::process::Output;

use common::{describe, replace_once, run, Sandbox};

fn sandbox(tag: &str) -> Sandbox {
    Sandbox::new("xrudder-guidance-input", tag)
}

/// Exit 2, no panic, stderr names the file and contains every one of `needles`.
fn assert_input_error(out: &Output, file: &Path, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "panic:\n{}", describe(out));
    assert_eq!(
        out.status.code(),
        Some(2),
        "expected exit 2:\n{}",
        describe(out)
    );
    let name = file.file_name().unwrap().to_string_lossy();
    assert!(
        stderr.contains(&*name),
        "stderr does not name the file `{name}`:\n{}",
        describe(out)
    );
    for n in needles {
        assert!(
            stderr.contains(n),
            "stderr does not contain `{n}`:\n{}",
            describe(out)
        );
    }
}

const SURVEY: &str = "survey-lawnmower.toml";
/// The first waypoint of the survey, as the file writes it.
const WP0: &str = "north_m = 200.0\neast_m = 0.0\ndepth_m = 5.0";
/// Its third waypoint.
const WP2: &str = "north_m = 0.0\neast_m = 100.0\ndepth_m = 5.0";

#[test]
fn a_non_finite_waypoint_position_is_refused() {
    for (from, to, key) in [
        ("north_m = 200.0", "north_m = nan", "north_m"),
        ("east_m = 0.0", "east_m = inf", "east_m"),
    ] {
        let sb = sandbox("wp-nonfinite");
        let s = sb.scenario(SURVEY);
        let to = WP0.replace(from, to);
        replace_once(&s, WP0, &to);
        let out = sb.simulate(&s);
        assert_input_error(&out, &s, &[&format!("waypoints[0].{key}"), "finite"]);
    }
}

#[test]
fn a_waypoint_at_the_position_of_the_one_before_is_refused() {
    let sb = sandbox("wp-same-as-previous");
    let s = sb.scenario(SURVEY);
    // waypoints[1] moved onto waypoints[0]: a leg of zero length.
    replace_once(
        &s,
        "north_m = 200.0\neast_m = 100.0\ndepth_m = 5.0",
        "north_m = 200.0\neast_m = 0.0\ndepth_m = 5.0",
    );
    let out = sb.simulate(&s);
    assert_input_error(
        &out,
        &s,
        &[
            "waypoints[1].north_m",
            "waypoints[0]",
            "two distinct points",
        ],
    );
}

#[test]
fn a_waypoint_repeating_an_earlier_one_is_refused() {
    let sb = sandbox("wp-duplicate");
    let s = sb.scenario(SURVEY);
    // waypoints[2] moved onto waypoints[0] (the leg from waypoints[1] is still 100 m).
    replace_once(&s, WP2, WP0);
    let out = sb.simulate(&s);
    assert_input_error(
        &out,
        &s,
        &["waypoints[2].north_m", "the same position as waypoints[0]"],
    );
}

#[test]
fn a_waypoint_at_the_start_is_refused() {
    let sb = sandbox("wp-at-start");
    let s = sb.scenario(SURVEY);
    replace_once(&s, WP0, "north_m = 0.0\neast_m = 0.0\ndepth_m = 5.0");
    let out = sb.simulate(&s);
    assert_input_error(&out, &s, &["waypoints[0].north_m", "the initial position"]);
}

#[test]
fn waypoint_depths_outside_the_envelope_are_refused() {
    // Deeper than the rated 100 m, and shallower than depth_min_m = 0.5 m.
    for (depth, shown) in [("150.0", "150 m"), ("0.2", "0.2 m")] {
        let sb = sandbox("wp-depth");
        let s = sb.scenario(SURVEY);
        replace_once(
            &s,
            WP2,
            &WP2.replace("depth_m = 5.0", &format!("depth_m = {depth}")),
        );
        let out = sb.simulate(&s);
        assert_input_error(
            &out,
            &s,
            &[
                "waypoints[2].depth_m",
                shown,
                "outside the vehicle's envelope",
                "envelope.rated_depth_m",
            ],
        );
    }
}

#[test]
fn an_initial_depth_or_command_depth_outside_the_envelope_is_refused() {
    let sb = sandbox("initial-depth");
    let s = sb.scenario(SURVEY);
    replace_once(&s, "[initial]\ndepth_m = 5.0", "[initial]\ndepth_m = 0.3");
    let out = sb.simulate(&s);
    assert_input_error(&out, &s, &["initial.depth_m", "envelope.depth_min_m"]);

    let sb = sandbox("command-depth");
    let s = sb.scenario("remus-depth-heading.toml");
    replace_once(&s, "depth_m = 12.0", "depth_m = 120.0");
    let out = sb.simulate(&s);
    assert_input_error(&out, &s, &["commands[1].depth_m", "120 m", "envelope"]);
}

#[test]
fn an_acceptance_radius_longer_than_a_leg_is_refused() {
    // The survey's legs between rows are 100 m long.
    let sb = sandbox("radius-guidance");
    let s = sb.scenario(SURVEY);
    replace_once(
        &s,
        "acceptance_radius_m = 5.0",
        "acceptance_radius_m = 150.0",
    );
    let out = sb.simulate(&s);
    assert_input_error(
        &out,
        &s,
        &[
            "waypoints[1].radius_m",
            "guidance.acceptance_radius_m",
            "100 m leg from waypoints[0]",
            // The rule relates the radius and both ends' positions: all are named.
            "waypoints[0].east_m",
            "waypoints[1].north_m",
        ],
    );

    let sb = sandbox("radius-waypoint");
    let s = sb.scenario(SURVEY);
    replace_once(&s, WP0, &format!("{WP0}\nradius_m = 250.0"));
    let out = sb.simulate(&s);
    assert_input_error(
        &out,
        &s,
        &[
            "waypoints[0].radius_m",
            "200 m leg from the initial position",
        ],
    );
}

#[test]
fn a_heading_rate_above_the_full_rudder_turn_is_refused() {
    let sb = sandbox("heading-rate");
    let s = sb.scenario(SURVEY);
    replace_once(
        &s,
        "[guidance]\n",
        "[guidance]\nheading_rate_max_dps = 100.0\n",
    );
    let out = sb.simulate(&s);
    assert_input_error(
        &out,
        &s,
        &[
            "guidance.heading_rate_max_dps",
            "100 deg/s",
            "more than the vehicle can turn",
        ],
    );
}

#[test]
fn a_depth_rate_above_u_sin_pitch_max_is_refused() {
    // Paper vehicle: U = 1.543 m/s, pitch_max 30 deg: U sin(30 deg) = 0.7715 m/s.
    let sb = sandbox("depth-rate");
    let s = sb.scenario(SURVEY);
    replace_once(&s, "[guidance]\n", "[guidance]\ndepth_rate_max_mps = 0.8\n");
    let out = sb.simulate(&s);
    assert_input_error(
        &out,
        &s,
        &[
            "guidance.depth_rate_max_mps",
            "0.8 m/s",
            "U sin(envelope.pitch_max_deg)",
        ],
    );
}

#[test]
fn commands_and_waypoints_together_are_refused() {
    let sb = sandbox("both");
    let s = sb.scenario("paper-heading.toml");
    let mut text = std::fs::read_to_string(&s).unwrap();
    text.push_str("\n[[waypoints]]\nnorth_m = 150.0\neast_m = 0.0\ndepth_m = 5.0\n");
    std::fs::write(&s, text).unwrap();
    let out = sb.simulate(&s);
    assert_input_error(&out, &s, &["key `waypoints`", "commands", "not both"]);
}

#[test]
fn an_envelope_without_rated_depth_is_refused() {
    let sb = sandbox("no-rated-depth");
    let v = sb.vehicle("remus100.toml");
    replace_once(&v, "rated_depth_m = 100.0\n", "");
    let out = run(["design".as_ref(), v.as_os_str()]);
    assert_input_error(&out, &v, &["envelope.rated_depth_m", "missing"]);
}

#[test]
fn an_envelope_that_excludes_the_trim_is_refused() {
    // REMUS 100 trims at -1.67 deg of pitch at its design speed (measured through this
    // refusal): a pitch limit of 1.5 deg leaves its own trim outside the envelope. The
    // vehicle file is named, not the scenario.
    let sb = sandbox("trim-pitch");
    let v = sb.vehicle("remus100.toml");
    replace_once(&v, "pitch_max_deg = 30.0", "pitch_max_deg = 1.5");
    let s = sb.scenario("remus-depth-heading.toml");
    let out = sb.simulate(&s);
    assert_input_error(
        &out,
        &v,
        &[
            "envelope.pitch_max_deg",
            "1.5 deg excludes the vehicle's own trim",
            "-1.67",
        ],
    );
    // 2 deg holds it.
    let sb = sandbox("trim-pitch-ok");
    let v = sb.vehicle("remus100.toml");
    replace_once(&v, "pitch_max_deg = 30.0", "pitch_max_deg = 2.0");
    let out = sb.simulate(&sb.scenario("remus-depth-heading.toml"));
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
}

#[test]
fn a_rated_depth_above_the_shallowest_depth_is_refused_naming_both() {
    // rated_depth_m 0.4 m with depth_min_m 0.5 m: the rule relates the two keys.
    let sb = sandbox("rated-shallow");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "rated_depth_m = 100.0", "rated_depth_m = 0.4");
    let out = run(["design".as_ref(), v.as_os_str()]);
    assert_input_error(
        &out,
        &v,
        &[
            "key `envelope.rated_depth_m`",
            "deeper than envelope.depth_min_m = 0.5 m",
        ],
    );
}
