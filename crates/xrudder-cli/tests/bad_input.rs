//! Integration tests of the `xrudder` CLI on bad input files.
//!
//! Contract: a bad vehicle or scenario file (missing key, wrong type, out-of-range value,
//! unknown preset, non-invertible mass matrix, ...) gives an error on stderr that names the
//! file, the key and the reason, the process exits with code 2, and it does not panic (101).
//! A failed `simulate` must not delete or truncate a CSV already in the output directory.
//!
//! Each test copies the shipped `vehicles/` and `scenarios/` into its own temporary
//! directory (same layout, so the scenarios' relative vehicle paths still resolve), changes
//! one thing by string replacement on the TOML text, and runs the binary.

mod common;

use std::path::Path;
use std::process::Output;

use common::{describe, replace_once, run, workspace_root, Sandbox};

fn sandbox(tag: &str) -> Sandbox {
    Sandbox::new("xrudder-bad-input", tag)
}

/// Delete the (single) line whose trimmed text starts with `prefix`.
fn delete_line(path: &Path, prefix: &str) {
    let text = std::fs::read_to_string(path).expect("read toml");
    let n = text
        .lines()
        .filter(|l| l.trim_start().starts_with(prefix))
        .count();
    assert_eq!(
        n,
        1,
        "expected one line starting with `{prefix}` in {}, found {n}",
        path.display()
    );
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| !l.trim_start().starts_with(prefix))
        .collect();
    std::fs::write(path, kept.join("\n") + "\n").expect("write toml");
}

fn design(vehicle: &Path, extra: &[&str]) -> Output {
    let mut args: Vec<std::ffi::OsString> = vec!["design".into(), vehicle.into()];
    args.extend(extra.iter().map(Into::into));
    run(args)
}

fn simulate(scenario: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args: Vec<std::ffi::OsString> = vec![
        "simulate".into(),
        scenario.into(),
        "--out".into(),
        out.into(),
    ];
    args.extend(extra.iter().map(Into::into));
    run(args)
}

/// The input-error contract: exit code 2, no panic, stderr names the file, and contains every
/// one of `needles` (the key and the reason).
fn assert_input_error(out: &Output, file: &Path, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("panicked"),
        "the CLI panicked:\n{}",
        describe(out)
    );
    assert_ne!(
        out.status.code(),
        Some(101),
        "the CLI panicked:\n{}",
        describe(out)
    );
    assert_eq!(
        out.status.code(),
        Some(2),
        "expected exit code 2 for bad input:\n{}",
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

// ---------------------------------------------------------------------------------------
// Vehicle file: parse errors (missing key, wrong type, unknown key)
// ---------------------------------------------------------------------------------------

#[test]
fn missing_mass_kg_is_named() {
    let sb = sandbox("missing-mass");
    let v = sb.vehicle("paper-xrudder.toml");
    delete_line(&v, "mass_kg =");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["mass_kg", "missing"]);
}

#[test]
fn wrong_type_mass_kg_is_named() {
    let sb = sandbox("wrong-type-mass");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "mass_kg = 68.0", "mass_kg = \"heavy\"");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["mass_kg", "invalid type"]);
}

#[test]
fn unknown_key_in_physical_is_named() {
    let sb = sandbox("unknown-key");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "[physical]\n", "[physical]\nmasss_kg = 1.0\n");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["masss_kg", "unknown field"]);
}

// ---------------------------------------------------------------------------------------
// Vehicle file: range and consistency checks
// ---------------------------------------------------------------------------------------

#[test]
fn negative_mass_is_rejected() {
    let sb = sandbox("negative-mass");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "mass_kg = 68.0", "mass_kg = -68.0");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["physical.mass_kg", "positive"]);
}

#[test]
fn negative_mass_is_rejected_remus() {
    let sb = sandbox("negative-mass-remus");
    let v = sb.vehicle("remus100.toml");
    replace_once(&v, "mass_kg = 30.48", "mass_kg = -30.48");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["physical.mass_kg", "positive"]);
}

#[test]
fn unknown_preset_on_command_line() {
    let sb = sandbox("preset-flag");
    let v = sb.vehicle("paper-xrudder.toml");
    let out = design(&v, &["--preset", "nonsense"]);
    assert_input_error(
        &out,
        &v,
        &[
            "linear_model.preset",
            "unknown preset",
            "nonsense",
            "paper-corrected",
            "paper-literal",
        ],
    );
}

#[test]
fn unknown_preset_in_file() {
    let sb = sandbox("preset-file");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "preset = \"paper-corrected\"", "preset = \"nonsense\"");
    let out = design(&v, &[]);
    assert_input_error(
        &out,
        &v,
        &[
            "linear_model.preset",
            "unknown preset",
            "nonsense",
            "paper-corrected",
            "paper-literal",
        ],
    );
}

#[test]
fn unknown_preset_on_simulate_command_line() {
    let sb = sandbox("preset-simulate");
    let s = sb.scenario("paper-depth.toml");
    let out = simulate(&s, &sb.out_dir(), &["--preset", "nonsense"]);
    assert_input_error(
        &out,
        Path::new("paper-xrudder.toml"),
        &[
            "linear_model.preset",
            "nonsense",
            "paper-corrected",
            "paper-literal",
        ],
    );
}

#[test]
fn preset_for_vehicle_without_presets() {
    let sb = sandbox("preset-remus");
    let v = sb.vehicle("remus100.toml");
    let out = design(&v, &["--preset", "paper-literal"]);
    assert_input_error(
        &out,
        &v,
        &["linear_model.preset", "no linear-model presets"],
    );
}

#[test]
fn indefinite_mass_matrix_is_rejected() {
    let sb = sandbox("indefinite-mass");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "z_qdot_kgm = -6.4", "z_qdot_kgm = -500.0");
    replace_once(&v, "m_wdot_kgm = -6.4", "m_wdot_kgm = -500.0");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["added_mass", "positive definite"]);
}

#[test]
fn asymmetric_added_mass_cross_terms_are_rejected() {
    let sb = sandbox("asymmetric-mass");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "y_rdot_kgm = 6.4", "y_rdot_kgm = 7.0");
    let out = design(&v, &[]);
    assert_input_error(
        &out,
        &v,
        &["added_mass", "symmetric", "y_rdot_kgm", "n_vdot_kgm"],
    );
}

#[test]
fn positive_added_mass_diagonal_is_rejected() {
    let sb = sandbox("positive-added-mass");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "z_wdot_kg = -71.0", "z_wdot_kg = 71.0");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["added_mass.z_wdot_kg", "negative"]);
}

#[test]
fn unknown_fin_model_is_rejected() {
    let sb = sandbox("fin-model");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "model = \"virtual\"", "model = \"flapping\"");
    let out = design(&v, &[]);
    assert_input_error(
        &out,
        &v,
        &["fins.model", "unknown value", "flapping", "virtual", "lift"],
    );
}

#[test]
fn lift_fins_with_linear_model_are_rejected() {
    let sb = sandbox("fin-model-lift");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "model = \"virtual\"", "model = \"lift\"");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["fins.model", "linear-model"]);
}

#[test]
fn stall_keys_are_checked() {
    // The stall and its fall must end before the flat plate's 45° peak.
    let sb = sandbox("stall-range");
    let v = sb.vehicle("remus100.toml");
    replace_once(&v, "stall_drop_deg = 5.0", "stall_drop_deg = 30.0");
    let out = design(&v, &[]);
    assert_input_error(
        &out,
        &v,
        &["fins.stall_drop_deg", "30", "fins.stall_deg", "at most 20"],
    );
    // A lever arm is the virtual model's: the per-fin model uses the fin's position.
    let sb = sandbox("stall-lever-lift");
    let v = sb.vehicle("remus100.toml");
    replace_once(
        &v,
        "stall_deg = 24.0",
        "stall_deg = 24.0\nstall_lever_m = 0.6",
    );
    let out = design(&v, &[]);
    assert_input_error(
        &out,
        &v,
        &["fins.stall_lever_m", "must not be given", "lift"],
    );
    // Post-stall parameters without a stall angle say so.
    let sb = sandbox("stall-missing");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "stall_deg = 30.0", "");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["fins.stall_drop_deg", "without fins.stall_deg"]);
    let sb = sandbox("stall-fraction");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "post_stall_fraction = 0.5", "post_stall_fraction = 1.5");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["fins.post_stall_fraction", "within", "1.5"]);
}

#[test]
fn fractional_deflection_sign_is_rejected() {
    let sb = sandbox("deflection-sign");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(
        &v,
        "deflection_sign = [-1.0, -1.0, 1.0, 1.0]",
        "deflection_sign = [0.5, -1.0, 1.0, 1.0]",
    );
    let out = design(&v, &[]);
    assert_input_error(
        &out,
        &v,
        &["fins.deflection_sign[0]", "must be 1 or -1", "0.5"],
    );
}

#[test]
fn effectiveness_above_one_is_rejected() {
    let sb = sandbox("effectiveness");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(
        &v,
        "effectiveness = [1.0, 1.0, 1.0, 1.0]",
        "effectiveness = [1.0, 1.0, 1.5, 1.0]",
    );
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["fins.effectiveness[2]", "within", "1.5"]);
}

#[test]
fn wrong_number_of_fins_is_rejected() {
    let sb = sandbox("fin-count");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(
        &v,
        "effectiveness = [1.0, 1.0, 1.0, 1.0]",
        "effectiveness = [1.0, 1.0, 1.0]",
    );
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["effectiveness"]);
}

#[test]
fn linear_coefficient_forbidden_with_linear_model() {
    let sb = sandbox("z-uw");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(
        &v,
        "linear_from = \"linear-model\"\n",
        "linear_from = \"linear-model\"\nz_uw = 1.0\n",
    );
    let out = design(&v, &[]);
    assert_input_error(
        &out,
        &v,
        &["hydrodynamics.z_uw", "must not be given", "linear_from"],
    );
}

#[test]
fn unknown_linear_from_is_rejected() {
    let sb = sandbox("linear-from");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(
        &v,
        "linear_from = \"linear-model\"",
        "linear_from = \"guess\"",
    );
    let out = design(&v, &[]);
    assert_input_error(
        &out,
        &v,
        &[
            "hydrodynamics.linear_from",
            "unknown value",
            "guess",
            "coefficients",
            "linear-model",
        ],
    );
}

#[test]
fn missing_linear_coefficient_with_coefficients() {
    let sb = sandbox("missing-z-uw");
    let v = sb.vehicle("remus100.toml");
    delete_line(&v, "z_uw =");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["hydrodynamics.z_uw", "missing"]);
}

#[test]
fn nonexistent_vehicle_file() {
    let sb = sandbox("no-vehicle");
    let v = sb.vehicle("does-not-exist.toml");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &[&*v.to_string_lossy(), "cannot read"]);
}

#[test]
fn vehicle_file_that_is_not_toml() {
    let sb = sandbox("not-toml");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "[physical]\n", "[physical\n");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["physical"]);
}

// ---------------------------------------------------------------------------------------
// Scenario file
// ---------------------------------------------------------------------------------------

#[test]
fn scenario_missing_vehicle_file() {
    let sb = sandbox("scn-vehicle");
    let s = sb.scenario("paper-depth.toml");
    replace_once(
        &s,
        "vehicle = \"../vehicles/paper-xrudder.toml\"",
        "vehicle = \"../vehicles/nope.toml\"",
    );
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["key `vehicle`", "nope.toml", "does not exist"]);
}

#[test]
fn scenario_control_dt_not_a_multiple_of_plant_dt() {
    let sb = sandbox("scn-control-dt");
    let s = sb.scenario("paper-depth.toml");
    replace_once(&s, "control_dt_s = 0.1", "control_dt_s = 0.015");
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["control_dt_s", "multiple", "plant_dt_s"]);
}

#[test]
fn scenario_commands_out_of_time_order() {
    let sb = sandbox("scn-order");
    let s = sb.scenario("paper-depth.toml");
    replace_once(&s, "time_s = 0.0", "time_s = 10.0");
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["commands[1].time_s", "time order"]);
}

#[test]
fn scenario_negative_duration() {
    let sb = sandbox("scn-duration");
    let s = sb.scenario("paper-depth.toml");
    replace_once(&s, "duration_s = 60.0", "duration_s = -60.0");
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["duration_s", "within", "-60"]);
}

#[test]
fn scenario_command_with_neither_depth_nor_heading() {
    let sb = sandbox("scn-empty-command");
    let s = sb.scenario("paper-depth.toml");
    delete_line(&s, "depth_m = 6.0");
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(
        &out,
        &s,
        &["commands[1]", "neither", "depth_m", "heading_deg"],
    );
}

#[test]
fn scenario_wrong_type_duration() {
    let sb = sandbox("scn-wrong-type");
    let s = sb.scenario("paper-depth.toml");
    replace_once(&s, "duration_s = 60.0", "duration_s = \"long\"");
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["duration_s", "invalid type"]);
}

#[test]
fn scenario_missing_duration() {
    let sb = sandbox("scn-missing-duration");
    let s = sb.scenario("paper-depth.toml");
    delete_line(&s, "duration_s =");
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["duration_s", "missing"]);
}

#[test]
fn scenario_unknown_key() {
    let sb = sandbox("scn-unknown-key");
    let s = sb.scenario("paper-depth.toml");
    replace_once(
        &s,
        "duration_s = 60.0",
        "duration_s = 60.0\nduraton_s = 60.0",
    );
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["duraton_s", "unknown field"]);
}

#[test]
fn scenario_with_bad_vehicle_names_the_vehicle_file() {
    let sb = sandbox("scn-bad-vehicle");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "mass_kg = 68.0", "mass_kg = -68.0");
    let s = sb.scenario("paper-depth.toml");
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &v, &["physical.mass_kg", "positive"]);
}

#[test]
fn nonexistent_scenario_file() {
    let sb = sandbox("no-scenario");
    let s = sb.scenario("does-not-exist.toml");
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &[&*s.to_string_lossy(), "cannot read"]);
}

#[test]
fn scenario_with_too_many_wave_components() {
    // 9999999999999999999 panicked with "capacity overflow"; 1e7 ran for minutes.
    for n in ["10001", "10000000", "9999999999999999999"] {
        let sb = sandbox("scn-components");
        let s = sb.scenario("lake-heading.toml");
        replace_once(&s, "components = 40", &format!("components = {n}"));
        let out = common::run_within(
            [
                std::ffi::OsStr::new("simulate"),
                s.as_os_str(),
                "--out".as_ref(),
                sb.out_dir().as_os_str(),
            ],
            std::time::Duration::from_secs(60),
        );
        assert_input_error(
            &out,
            &s,
            &["environment.waves.components", "at most 10000", n],
        );
    }
}

// ---------------------------------------------------------------------------------------
// Files that are not regular files, or too large: refused before reading, not read forever
// ---------------------------------------------------------------------------------------

/// How long a refused input may take (it is refused before being read).
const REFUSE_WITHIN: std::time::Duration = std::time::Duration::from_secs(60);

fn design_within(vehicle: &Path) -> Output {
    common::run_within(
        [std::ffi::OsStr::new("design"), vehicle.as_os_str()],
        REFUSE_WITHIN,
    )
}

#[test]
fn design_of_dev_zero_is_refused() {
    let p = Path::new("/dev/zero");
    let out = design_within(p);
    assert_input_error(&out, p, &["/dev/zero", "not a regular file"]);
}

#[test]
fn design_of_a_fifo_is_refused() {
    let sb = sandbox("fifo");
    let fifo = sb.vehicle("fifo.toml");
    let st = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("run mkfifo");
    assert!(st.success(), "mkfifo failed: {st:?}");
    let out = design_within(&fifo);
    assert_input_error(&out, &fifo, &["fifo.toml", "not a regular file"]);
}

#[test]
fn design_of_a_directory_is_refused() {
    let sb = sandbox("dir-vehicle");
    let dir = sb.vehicle("dir.toml");
    std::fs::create_dir_all(&dir).expect("create dir");
    let out = design_within(&dir);
    assert_input_error(&out, &dir, &["dir.toml", "is a directory"]);
}

#[test]
fn design_of_an_oversized_file_is_refused() {
    let sb = sandbox("big-vehicle");
    let big = sb.vehicle("big.toml");
    // Sparse: 5 MiB of zeros that take no disk space.
    let f = std::fs::File::create(&big).expect("create file");
    f.set_len(5 * 1024 * 1024).expect("set_len");
    drop(f);
    let out = design_within(&big);
    assert_input_error(&out, &big, &["big.toml", "5242880 bytes", "4194304"]);
}

#[test]
fn scenario_whose_vehicle_is_a_directory() {
    let sb = sandbox("scn-vehicle-dir");
    std::fs::create_dir_all(sb.vehicle("dir.toml")).expect("create dir");
    let s = sb.scenario("paper-depth.toml");
    replace_once(
        &s,
        "vehicle = \"../vehicles/paper-xrudder.toml\"",
        "vehicle = \"../vehicles/dir.toml\"",
    );
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["key `vehicle`", "dir.toml", "is a directory"]);
}

#[test]
fn scenario_that_is_a_fifo_is_refused() {
    let sb = sandbox("scn-fifo");
    let fifo = sb.scenario("fifo.toml");
    let st = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("run mkfifo");
    assert!(st.success(), "mkfifo failed: {st:?}");
    let out = common::run_within(
        [
            std::ffi::OsStr::new("simulate"),
            fifo.as_os_str(),
            "--out".as_ref(),
            sb.out_dir().as_os_str(),
        ],
        REFUSE_WITHIN,
    );
    assert_input_error(&out, &fifo, &["fifo.toml", "not a regular file"]);
}

// ---------------------------------------------------------------------------------------
// Nothing already written is lost
// ---------------------------------------------------------------------------------------

const SENTINEL: &str = "sentinel,do,not,touch\n1,2,3,4\n";

fn assert_sentinel_kept(csv: &Path, out: &Output) {
    let after = std::fs::read_to_string(csv).unwrap_or_else(|e| {
        panic!(
            "{} was removed by a failed run ({e}):\n{}",
            csv.display(),
            describe(out)
        )
    });
    assert_eq!(
        after,
        SENTINEL,
        "{} was changed by a failed run:\n{}",
        csv.display(),
        describe(out)
    );
}

#[test]
fn failed_simulate_bad_vehicle_keeps_existing_csv() {
    let sb = sandbox("keep-csv-vehicle");
    let dir = sb.out_dir();
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("lqr.csv");
    std::fs::write(&csv, SENTINEL).unwrap();

    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "mass_kg = 68.0", "mass_kg = -68.0");
    let s = sb.scenario("paper-depth.toml");
    let out = simulate(&s, &dir, &[]);
    assert_sentinel_kept(&csv, &out);
    assert_input_error(&out, &v, &["physical.mass_kg", "positive"]);
}

#[test]
fn failed_simulate_bad_scenario_keeps_existing_csv() {
    let sb = sandbox("keep-csv-scenario");
    let dir = sb.out_dir();
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("lqr.csv");
    std::fs::write(&csv, SENTINEL).unwrap();

    let s = sb.scenario("paper-heading.toml");
    replace_once(&s, "control_dt_s = 0.1", "control_dt_s = 0.015");
    let out = simulate(&s, &dir, &["--controller", "lqr"]);
    assert_sentinel_kept(&csv, &out);
    assert_input_error(&out, &s, &["control_dt_s", "multiple"]);
}

#[test]
fn failed_simulate_unknown_preset_keeps_existing_csv() {
    let sb = sandbox("keep-csv-preset");
    let dir = sb.out_dir();
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("lqr.csv");
    std::fs::write(&csv, SENTINEL).unwrap();

    let s = sb.scenario("paper-depth.toml");
    let out = simulate(&s, &dir, &["--preset", "nonsense"]);
    assert_sentinel_kept(&csv, &out);
    assert_input_error(
        &out,
        Path::new("paper-xrudder.toml"),
        &["linear_model.preset", "nonsense"],
    );
}

// ---------------------------------------------------------------------------------------
// Good runs
// ---------------------------------------------------------------------------------------

#[test]
fn good_simulate_writes_csv() {
    let sb = sandbox("good-simulate");
    let dir = sb.out_dir();
    let s = workspace_root().join("scenarios/paper-depth.toml");
    let out = simulate(&s, &dir, &[]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "simulate failed:\n{}",
        describe(&out)
    );
    let csv = std::fs::read_to_string(dir.join("lqr.csv")).expect("lqr.csv written");
    let header = csv.lines().next().expect("csv has a header");
    assert!(
        header.starts_with("time_s,x_m,y_m,depth_m"),
        "unexpected header: {header}"
    );
    assert!(
        header.split(',').any(|c| c == "fin4_deg"),
        "header lacks fin4_deg: {header}"
    );
    assert!(csv.lines().count() > 2, "csv has no data rows");
    let ncols = header.split(',').count();
    let row = csv.lines().nth(1).unwrap();
    assert_eq!(
        row.split(',').count(),
        ncols,
        "first data row has a different column count"
    );
    assert!(
        !dir.join("lqr.csv.tmp").exists(),
        "a temporary file was left behind in the output directory"
    );
}

#[test]
fn good_simulate_overwrites_existing_csv() {
    let sb = sandbox("good-simulate-overwrite");
    let dir = sb.out_dir();
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("lqr.csv"), SENTINEL).unwrap();
    let s = sb.scenario("paper-depth.toml");
    let out = simulate(&s, &dir, &[]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "simulate failed:\n{}",
        describe(&out)
    );
    let csv = std::fs::read_to_string(dir.join("lqr.csv")).unwrap();
    assert!(
        csv.starts_with("time_s,x_m,y_m,depth_m"),
        "lqr.csv not replaced by the new run"
    );
}

#[test]
fn good_design_json_parses() {
    let v = workspace_root().join("vehicles/paper-xrudder.toml");
    let out = design(&v, &["--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "design failed:\n{}",
        describe(&out)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("stdout is not JSON ({e}):\n{}", describe(&out)));
    let k = json
        .pointer("/lqr/vertical/K")
        .and_then(|k| k.as_array())
        .unwrap_or_else(|| panic!("no lqr.vertical.K array in:\n{json:#}"));
    assert_eq!(k.len(), 1, "lqr.vertical.K should have 1 row: {k:?}");
    let row = k[0].as_array().expect("K row is an array");
    assert_eq!(
        row.len(),
        4,
        "lqr.vertical.K should have 4 columns: {row:?}"
    );
    assert!(
        row.iter().all(|x| x.as_f64().is_some()),
        "K entries not numbers: {row:?}"
    );
    // On the literal Table 1 the gains are README's test vectors (quoted to 6 decimals).
    // The paper's continuous design (the default is a discrete LQR at the period).
    let out = design(
        &v,
        &[
            "--json",
            "--preset",
            "paper-literal",
            "--lqr-design",
            "continuous",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    for (plane, want) in [
        ("vertical", &[-0.994972, 0.473876, 0.738647, -0.872665][..]),
        ("horizontal", &[0.210865, -2.197568, -0.833333][..]),
    ] {
        let k: Vec<f64> = json["lqr"][plane]["K"][0]
            .as_array()
            .unwrap_or_else(|| panic!("no lqr.{plane}.K"))
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(k.len(), want.len(), "{plane}: {k:?}");
        for (g, w) in k.iter().zip(want) {
            assert!((g - w).abs() < 1e-6, "{plane}: K = {k:?}, want {want:?}");
        }
    }
}

#[test]
fn good_design_text_remus() {
    let v = workspace_root().join("vehicles/remus100.toml");
    let out = design(&v, &[]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "design failed:\n{}",
        describe(&out)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for want in [
        "vehicle: remus100",
        "vertical plane",
        "horizontal plane",
        "roll:",
    ] {
        assert!(text.contains(want), "no `{want}` in:\n{text}");
    }
    // One closed-loop spectrum per plane, every eigenvalue in the left half-plane.
    let eig_lines: Vec<&str> = text
        .lines()
        .filter_map(|l| l.trim().strip_prefix("eig(A - B K) = "))
        .collect();
    assert_eq!(eig_lines.len(), 3, "{text}");
    for line in eig_lines {
        for e in line.split(", ") {
            // "-1.1460+0.7124j" or "-0.1270": the real part is the leading number.
            let end = e[1..].find(['+', '-']).map_or(e.len(), |i| i + 1);
            let re: f64 = e[..end].parse().unwrap_or_else(|_| panic!("{e} in {line}"));
            assert!(re < 0.0, "unstable closed-loop eigenvalue {e}: {line}");
        }
    }
}

// ---------------------------------------------------------------------------------------
// Issue 10 reproducers: the key named is the key (never a value nor a doubled segment),
// arrays have their exact length, numbers are short, bounds, flags, exit-1 files
// ---------------------------------------------------------------------------------------

/// stderr contains none of `needles`.
fn assert_not_in(out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    for n in needles {
        assert!(
            !stderr.contains(n),
            "stderr contains `{n}`:\n{}",
            describe(out)
        );
    }
}

#[test]
fn an_entry_of_a_multi_line_array_is_named_by_its_index() {
    // The line-based guess named the value: `fins.true`.
    let sb = sandbox("multiline-array");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(
        &v,
        "roll_angles_deg = [45.0, 135.0, 225.0, 315.0]",
        "roll_angles_deg = [\n  45.0,\n  true,\n  225.0,\n  315.0,\n]",
    );
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["key `fins.roll_angles_deg[1]`", "invalid type"]);
    assert_not_in(&out, &["fins.true"]);
}

#[test]
fn a_wrong_type_in_an_array_of_tables_is_named_with_its_index() {
    // Was `commands.commands` or `commands.time_s` with no index.
    let sb = sandbox("commands-index");
    let s = sb.scenario("paper-heading.toml");
    let text = std::fs::read_to_string(&s).unwrap();
    let second = text.match_indices("[[commands]]").nth(1).unwrap().0;
    let (head, tail) = text.split_at(second);
    let tail = tail.replacen("time_s = ", "time_s = \"soon\" # ", 1);
    std::fs::write(&s, format!("{head}{tail}")).unwrap();
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["key `commands[1].time_s`", "invalid type"]);
    assert_not_in(&out, &["commands.commands"]);
}

#[test]
fn a_missing_key_of_an_array_of_tables_is_named_with_its_index() {
    let sb = sandbox("commands-missing");
    let s = sb.scenario("paper-heading.toml");
    let text = std::fs::read_to_string(&s).unwrap();
    let second = text.match_indices("[[commands]]").nth(1).unwrap().0;
    let (head, tail) = text.split_at(second);
    let tail: Vec<&str> = tail
        .lines()
        .filter(|l| !l.trim_start().starts_with("time_s"))
        .collect();
    std::fs::write(&s, format!("{head}{}\n", tail.join("\n"))).unwrap();
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["key `commands[1].time_s`", "missing field"]);
}

#[test]
fn an_unknown_table_is_named_once() {
    // Was `extra.extra`.
    let sb = sandbox("unknown-table");
    let v = sb.vehicle("paper-xrudder.toml");
    let text = std::fs::read_to_string(&v).unwrap();
    std::fs::write(&v, format!("{text}\n[extra]\nextra = 1\n")).unwrap();
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["key `extra`", "unknown field"]);
    assert_not_in(&out, &["extra.extra"]);
}

#[test]
fn a_duplicate_key_is_named() {
    let sb = sandbox("duplicate-key");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "mass_kg = 68.0", "mass_kg = 68.0\nmass_kg = 70.0");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["key `physical.mass_kg`", "duplicate key"]);
}

#[test]
fn a_wrong_type_of_a_bool_names_the_key_not_the_value() {
    // Was `` key `1.5` ``.
    let sb = sandbox("bool-type");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "\ncoriolis = true", "\ncoriolis = 1.5");
    let out = design(&v, &[]);
    assert_input_error(
        &out,
        &v,
        &["key `added_mass.coriolis`", "expected a boolean"],
    );
    assert_not_in(&out, &["key `1.5`"]);
}

#[test]
fn arrays_with_extra_entries_are_refused() {
    // Five or six entries where four are required were read as the first four.
    for (from, to, key) in [
        (
            "roll_angles_deg = [45.0, 135.0, 225.0, 315.0]",
            "roll_angles_deg = [45.0, 135.0, 225.0, 315.0, 0.0]",
            "fins.roll_angles_deg",
        ),
        (
            "effectiveness = [1.0, 1.0, 1.0, 1.0]",
            "effectiveness = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
            "fins.effectiveness",
        ),
    ] {
        let sb = sandbox("array-extra");
        let v = sb.vehicle("paper-xrudder.toml");
        replace_once(&v, from, to);
        let out = design(&v, &[]);
        assert_input_error(&out, &v, &[&format!("key `{key}`"), "exactly 4"]);
    }
    let sb = sandbox("weights-extra");
    let s = sb.scenario("fin-failure.toml");
    let text = std::fs::read_to_string(&s).unwrap();
    let text = if text.contains("[allocation]") {
        text.replacen(
            "[allocation]",
            "[allocation]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]",
            1,
        )
    } else {
        format!("{text}\n[allocation]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\n")
    };
    std::fs::write(&s, text).unwrap();
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["key `allocation.weights`", "exactly 4"]);
}

#[test]
fn huge_numbers_are_printed_short() {
    // Printed with about 300 digits.
    let sb = sandbox("short-numbers");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "\nmax_deg = 25.0", "\nmax_deg = 1e300");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["key `fins.max_deg`", "got 1e300"]);
    let sb = sandbox("short-numbers-small");
    let s = sb.scenario("paper-depth.toml");
    replace_once(&s, "plant_dt_s = 0.01", "plant_dt_s = 1e-300");
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["key `plant_dt_s`", "1e-300"]);
    assert_not_in(&out, &["0000000000"]);
    // A value serde quotes in full (a float where a whole number is needed).
    let sb = sandbox("short-numbers-serde");
    let s = sb.scenario("fin-failure.toml");
    let text = std::fs::read_to_string(&s).unwrap();
    let at = text.find("fin = ").expect("fin-failure has a fault");
    let end = at + text[at..].find('\n').unwrap();
    std::fs::write(&s, format!("{}fin = 1e-300{}", &text[..at], &text[end..])).unwrap();
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["key `faults[0].fin`", "1e-300"]);
    assert_not_in(&out, &["0000000000"]);
}

#[test]
fn a_huge_mass_is_blamed_on_the_mass() {
    // Was blamed on the added-mass cross terms.
    let sb = sandbox("huge-mass");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "mass_kg = 68.0", "mass_kg = 1e300");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["key `physical.mass_kg`", "1e300"]);
    assert_not_in(&out, &["cross terms"]);
}

#[test]
fn an_asymmetric_cross_term_names_both_keys() {
    let sb = sandbox("asymmetric-pair");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "m_wdot_kgm = -6.4", "m_wdot_kgm = -7.0");
    let out = design(&v, &[]);
    assert_input_error(
        &out,
        &v,
        &[
            "added_mass.z_qdot_kgm",
            "added_mass.m_wdot_kgm",
            "symmetric",
        ],
    );
}

#[test]
fn a_cross_key_range_names_the_other_key() {
    // z_g is bounded by the length: a tiny length names both.
    let sb = sandbox("zg-length");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "length_m = 2.2", "length_m = 0.01");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["key `physical.z_g_m`", "physical.length_m"]);
}

#[test]
fn wave_and_heading_bounds_are_enforced() {
    for (from, to, key) in [
        ("hs_m = 0.3", "hs_m = 25.0", "environment.waves.hs_m"),
        ("hs_m = 0.3", "hs_m = 1e300", "environment.waves.hs_m"),
        // Steeper than a sea state can be (Hs/λp 0.21 > 1/15): the height is named.
        ("hs_m = 0.3", "hs_m = 4.0", "environment.waves.hs_m"),
        ("tp_s = 3.5", "tp_s = 0.5", "environment.waves.tp_s"),
        ("tp_s = 3.5", "tp_s = 40.0", "environment.waves.tp_s"),
        ("gamma = 3.3", "gamma = 0.5", "environment.waves.gamma"),
        (
            "\ndirection_deg = 150.0",
            "\ndirection_deg = 1e300",
            "environment.waves.direction_deg",
        ),
        (
            "current_direction_deg = 150.0",
            "current_direction_deg = 720.0",
            "environment.current_direction_deg",
        ),
    ] {
        let sb = sandbox("wave-bounds");
        let s = sb.scenario("lake-heading.toml");
        replace_once(&s, from, to);
        let out = simulate(&s, &sb.out_dir(), &[]);
        assert_input_error(&out, &s, &[&format!("key `{key}`")]);
    }
    // initial.heading_deg = 1e300 ran with MRAC and wrote mrac_error_h = inf in every row.
    let sb = sandbox("heading-bound");
    let s = sb.scenario("paper-heading.toml");
    let text = std::fs::read_to_string(&s).unwrap();
    let i = text.find("[initial]").unwrap();
    let text = format!(
        "{}{}",
        &text[..i],
        text[i..].replacen("heading_deg = 0.0", "heading_deg = 1e300", 1)
    );
    std::fs::write(&s, text).unwrap();
    let out = simulate(&s, &sb.out_dir(), &["--controller", "mrac"]);
    assert_input_error(&out, &s, &["key `initial.heading_deg`", "360", "1e300"]);
    let sb = sandbox("command-heading-bound");
    let s = sb.scenario("paper-heading.toml");
    replace_once(&s, "heading_deg = 60.0", "heading_deg = 720.0");
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["key `commands[1].heading_deg`", "360"]);
}

#[test]
fn a_command_with_neither_channel_names_both_keys() {
    let sb = sandbox("neither-channel");
    let s = sb.scenario("paper-heading.toml");
    delete_line(&s, "heading_deg = 60.0");
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(
        &out,
        &s,
        &["commands[1].depth_m", "commands[1].heading_deg"],
    );
}

#[test]
fn an_unknown_preset_of_the_scenario_names_its_preset_key() {
    let sb = sandbox("scn-preset");
    let s = sb.scenario("paper-depth.toml");
    let text = std::fs::read_to_string(&s).unwrap();
    let at = text
        .find("preset = ")
        .expect("paper-depth names its preset");
    let end = at + text[at..].find('\n').unwrap();
    std::fs::write(
        &s,
        format!("{}preset = \"fuzz\"{}", &text[..at], &text[end..]),
    )
    .unwrap();
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["key `preset`", "unknown preset \"fuzz\""]);
}

#[test]
fn an_unknown_preset_flag_is_named() {
    let ws = workspace_root();
    for args in [
        vec!["design", "vehicles/paper-xrudder.toml", "--preset", "foo"],
        vec![
            "design",
            "vehicles/remus100.toml",
            "--preset",
            "paper-corrected",
        ],
    ] {
        let out = run(&args);
        assert_input_error(
            &out,
            &ws.join(args[1]),
            &["--preset", "linear_model.preset"],
        );
    }
}

#[test]
fn design_and_analyze_refuse_an_unknown_allocation() {
    for cmd in ["design", "analyze"] {
        let out = run([cmd, "vehicles/paper-xrudder.toml", "--allocation", "foo"]);
        assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("--allocation"), "{}", describe(&out));
        assert!(stderr.contains("pseudo-inverse"), "{}", describe(&out));
    }
}

#[test]
fn seeds_that_would_wrap_are_refused() {
    let out = run([
        "montecarlo",
        "scenarios/paper-heading.toml",
        "--runs",
        "2",
        "--seed",
        "18446744073709551615",
        "--controllers",
        "lqr",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--seed") && stderr.contains("18446744073709551614"),
        "{}",
        describe(&out)
    );
}

#[test]
fn a_refused_design_names_the_file() {
    // Exit 1 (a refusal that needs the built model) named no file. A vehicle that cannot
    // pitch: the vertical LQR pair is not controllable.
    let sb = sandbox("exit1-file");
    let v = sb.vehicle("remus100.toml");
    let text = std::fs::read_to_string(&v).unwrap();
    let at = text.find("iy_kgm2 = ").unwrap();
    let end = at + text[at..].find('\n').unwrap();
    std::fs::write(&v, format!("{}iy_kgm2 = 1e9{}", &text[..at], &text[end..])).unwrap();
    let out = design(&v, &[]);
    assert_eq!(out.status.code(), Some(1), "{}", describe(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("remus100.toml"), "{}", describe(&out));
}

#[test]
fn a_trim_that_fails_on_the_stall_or_the_propeller_torque_names_the_keys() {
    // Values inside the keys' ranges whose trim fails (found by review): a stall below a trim
    // fin's incidence, a torque curve whose torque the roll fins cannot hold. Exit 1 (the
    // built model refuses), the file and the keys named.
    for (tag, from, to, key) in [
        ("stall", "stall_deg = 24", "stall_deg = 5", "fins.stall_deg"),
        ("torque", "kq0 = 0.2654", "kq0 = 2.0", "propulsion.kq0"),
    ] {
        let sb = sandbox(&format!("trim-{tag}"));
        let v = sb.vehicle("remus100.toml");
        replace_once(&v, from, to);
        let out = design(&v, &[]);
        assert_eq!(out.status.code(), Some(1), "{}", describe(&out));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("remus100.toml") && stderr.contains(key),
            "{tag}: {}",
            describe(&out)
        );
    }
}

#[test]
fn a_rule_against_another_key_names_it() {
    // Found by the fuzzer: each message named only one key of the pair.
    let cases: [(&str, &str, &str, &[&str]); 5] = [
        (
            "fin-failure.toml",
            "known_at_s = 8.0",
            "known_at_s = 1.0",
            &["key `faults[0].known_at_s`", "faults[0].time_s"],
        ),
        (
            "paper-heading.toml",
            "time_s = 0.0",
            "time_s = 8.0",
            &["key `commands[1].time_s`", "commands[0].time_s"],
        ),
        (
            "fin-failure.toml",
            "control_dt_s = 0.1",
            "control_dt_s = 2.0",
            &["key `fault_detection.persistence_s`", "control_dt_s = 2 s"],
        ),
        (
            "fin-failure.toml",
            "angle_deg = 10.0",
            "angle_deg = 30.0",
            &["key `faults[0].angle_deg`", "fins.max_deg", "±25 deg"],
        ),
        (
            "lake-heading.toml",
            "speed_sigma_mps = 0.03",
            "# speed_sigma_mps = 0.03",
            &[
                "key `environment.current_variation.speed_tau_s`",
                "environment.current_variation.speed_sigma_mps",
            ],
        ),
    ];
    for (file, from, to, needles) in cases {
        let sb = sandbox("pair-rule");
        let s = sb.scenario(file);
        let text = std::fs::read_to_string(&s).unwrap();
        let at = text
            .find(&format!("\n{from}"))
            .unwrap_or_else(|| panic!("`{from}` in {file}"));
        let text = format!("{}\n{to}{}", &text[..at], &text[at + 1 + from.len()..]);
        std::fs::write(&s, text).unwrap();
        let out = simulate(&s, &sb.out_dir(), &[]);
        assert_input_error(&out, &s, needles);
    }
}

#[test]
fn a_stall_fall_past_its_end_names_both_keys() {
    // Found by review: with fins.stall_deg = 40 the default 5 deg fall ends past 44 deg, and
    // the message named only fins.stall_drop_deg, with a value the file does not give.
    let sb = sandbox("stall-pair");
    let v = sb.vehicle("remus100.toml");
    replace_once(&v, "stall_deg = 24", "stall_deg = 40");
    replace_once(&v, "stall_drop_deg = 5", "# stall_drop_deg = 5");
    let out = design(&v, &[]);
    assert_input_error(
        &out,
        &v,
        &[
            "key `fins.stall_drop_deg`",
            "fins.stall_deg",
            "(its default)",
        ],
    );
}

#[test]
fn a_tiny_bryson_maximum_is_refused_on_loading() {
    // Was an exit-1 design refusal printing 1e-300 with 300 digits.
    let sb = sandbox("bryson-tiny");
    let v = sb.vehicle("remus100.toml");
    replace_once(&v, "p_max_radps = 0.5", "p_max_radps = 1e-300");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["key `controller.roll.p_max_radps`", "1e-300"]);
    assert_not_in(&out, &["0000000000"]);
    // The input maxima too (fuzz seed 3 case 23245: an infinite R refused the design with
    // exit 0 in a compare, the reason printing "NaN").
    let sb = sandbox("bryson-input");
    let v = sb.vehicle("remus100.toml");
    let line = std::fs::read_to_string(&v)
        .unwrap()
        .lines()
        .find(|l| l.trim_start().starts_with("rudder_max_deg"))
        .unwrap()
        .to_string();
    replace_once(&v, &line, "rudder_max_deg = 1e-300");
    let out = design(&v, &[]);
    assert_input_error(
        &out,
        &v,
        &["key `controller.horizontal.rudder_max_deg`", "1e-300"],
    );
    // And a design speed of 1e-300 failed the trim, printed in full, the file named twice.
    let sb = sandbox("speed-tiny");
    let v = sb.vehicle("paper-xrudder.toml");
    let text = std::fs::read_to_string(&v).unwrap();
    let at = text.find("design_speed_mps = ").unwrap();
    let end = at + text[at..].find('\n').unwrap();
    std::fs::write(
        &v,
        format!("{}design_speed_mps = 1e-300{}", &text[..at], &text[end..]),
    )
    .unwrap();
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["key `physical.design_speed_mps`", "1e-300"]);
    assert_not_in(&out, &["0000000000"]);
}

#[test]
fn control_dt_flag_is_bounded_and_numbers_are_short() {
    // --control-dt 1e300 gave NaN in the design's output with exit 0.
    for (flag, value, needle) in [
        (
            "--control-dt",
            "1e300",
            "--control-dt must be within [1e-5, 10] s, got 1e300",
        ),
        ("--control-dt", "0", "--control-dt"),
        ("--l1-ts", "1e300", "Ts = 1e300 s"),
    ] {
        let out = run(["design", "vehicles/paper-xrudder.toml", flag, value]);
        assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(needle), "{}", describe(&out));
        assert_not_in(&out, &["0000000000"]);
    }
}

#[test]
fn an_enumerated_key_given_a_table_is_named() {
    // Read as the tagged variant `a`: was `allocation.saturation.a`.
    let sb = sandbox("enum-table");
    let s = sb.scenario("fin-failure.toml");
    replace_once(&s, "saturation = \"priority\"", "saturation = { a = 1 }");
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(
        &out,
        &s,
        &["key `allocation.saturation`", "unknown variant"],
    );
    assert_not_in(&out, &["allocation.saturation.a"]);
}

// ---------------------------------------------------------------------------------------
// Plant profiles
// ---------------------------------------------------------------------------------------

#[test]
fn positive_paper_profile_damping_is_named() {
    let sb = sandbox("paper-profile-damping");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "y_vabsv = -227.0", "y_vabsv = 227.0");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["profiles.paper.hydrodynamics.y_vabsv"]);
}

#[test]
fn unknown_key_in_a_profile_is_named() {
    let sb = sandbox("paper-profile-unknown");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(
        &v,
        "[profiles.paper.hydrodynamics]\n",
        "[profiles.paper.hydrodynamics]\nx_uabsu = -1.0\n",
    );
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["x_uabsu", "unknown field"]);
}

#[test]
fn unknown_plant_profile_is_named() {
    let sb = sandbox("plant-profile-unknown");
    let s = sb.scenario("lake-heading.toml");
    replace_once(&s, "profile = \"default\"  ", "profile = \"realistic\"");
    let out = simulate(&s, &sb.out_dir(), &[]);
    assert_input_error(&out, &s, &["plant.profile", "paper"]);
}

// ---------------------------------------------------------------------------------------
// Vehicle file: [propulsion]
// ---------------------------------------------------------------------------------------

#[test]
fn unknown_propulsion_model_is_rejected() {
    let sb = sandbox("propulsion-model");
    let v = sb.vehicle("remus100.toml");
    replace_once(&v, "model = \"propeller\"", "model = \"paddle\"");
    let out = design(&v, &[]);
    assert_input_error(
        &out,
        &v,
        &[
            "propulsion.model",
            "unknown value",
            "paddle",
            "constant",
            "propeller",
        ],
    );
}

#[test]
fn missing_propeller_diameter_is_named() {
    let sb = sandbox("propeller-diameter");
    let v = sb.vehicle("remus100.toml");
    replace_once(&v, "diameter_m = 0.14\n", "");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["propulsion.diameter_m", "missing"]);
}

#[test]
fn zero_propeller_diameter_is_rejected() {
    let sb = sandbox("propeller-diameter-zero");
    let v = sb.vehicle("paper-xrudder.toml");
    replace_once(&v, "diameter_m = 0.163", "diameter_m = 0.0");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["propulsion.diameter_m", "positive"]);
}

#[test]
fn wake_fraction_out_of_range_is_rejected() {
    let sb = sandbox("propeller-wake");
    let v = sb.vehicle("remus100.toml");
    replace_once(&v, "wake_fraction = 0.056", "wake_fraction = 1.5");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["propulsion.wake_fraction", "within"]);
}

#[test]
fn zero_shaft_time_constant_is_rejected() {
    let sb = sandbox("propeller-tau");
    let v = sb.vehicle("remus100.toml");
    replace_once(
        &v,
        "shaft_time_constant_s = 1.0",
        "shaft_time_constant_s = 0.0",
    );
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["propulsion.shaft_time_constant_s", "within"]);
}

#[test]
fn propeller_key_with_constant_thrust_is_rejected() {
    let sb = sandbox("propeller-constant");
    let v = sb.vehicle("remus100.toml");
    replace_once(&v, "model = \"propeller\"", "model = \"constant\"");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["propulsion.diameter_m", "must not be given"]);
}

#[test]
fn shaft_limit_below_the_trim_shaft_speed_is_rejected() {
    let sb = sandbox("propeller-max");
    let v = sb.vehicle("remus100.toml");
    replace_once(&v, "max_shaft_rps = 25.4167", "max_shaft_rps = 5.0");
    let out = design(&v, &[]);
    assert_input_error(&out, &v, &["propulsion.max_shaft_rps", "shaft speed"]);
}
