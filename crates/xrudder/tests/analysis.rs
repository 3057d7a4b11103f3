//! Frequency-domain and L1-norm analysis (math.md 4, paper Fig. 5): Bode and L1 norms of
//! known systems, the filter attenuation figures, and the plane analyses of both presets.
//!
//! The numerical L1 norm is measured 5e-9 to 9e-9 (relative) below the exact values here;
//! the norm tolerances are 3e-8.

mod common;

use common::{designs, designs_with};
use nalgebra::{Complex, DMatrix};
use xrudder::design::l1::{L1Config, L1PlaneDesign};
use xrudder::evaluate::analysis::{
    analyze_plane, attenuation_db, bode, logspace, plane_maps, stability_check, PlaneAnalysis,
};
use xrudder::linalg::StateSpace;

fn planes(preset: &str) -> [(&'static str, L1PlaneDesign); 2] {
    let d = designs(preset);
    [("vertical", d.l1.0), ("horizontal", d.l1.1)]
}

fn c(re: f64, im: f64) -> Complex<f64> {
    Complex::new(re, im)
}

fn first_order(k: f64, a: f64) -> StateSpace {
    StateSpace::new(
        DMatrix::from_element(1, 1, -a),
        DMatrix::from_element(1, 1, k),
        DMatrix::from_element(1, 1, 1.0),
        DMatrix::zeros(1, 1),
    )
    .unwrap()
}

/// k ωn² / (s² + 2ζωn s + ωn²) in controllable form, plus a feedthrough `d`.
fn second_order(k: f64, wn: f64, z: f64, d: f64) -> StateSpace {
    StateSpace::new(
        DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -wn * wn, -2.0 * z * wn]),
        DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
        DMatrix::from_row_slice(1, 2, &[k * wn * wn, 0.0]),
        DMatrix::from_element(1, 1, d),
    )
    .unwrap()
}

#[test]
fn bode_of_a_first_order_system() {
    let (k, a) = (3.0, 2.0);
    let g = first_order(k, a);
    let w = [1e-3, 0.1, 0.5, 2.0, 7.0, 100.0];
    let b = bode(&g, 0, 0, &w);
    // Measured errors at most 1.8e-15 dB, 4.4e-16°, 2.2e-16 in magnitude.
    for (i, &wi) in w.iter().enumerate() {
        let mag = k / (wi * wi + a * a).sqrt();
        let ph = -(wi / a).atan().to_degrees();
        assert!(
            (b.magnitude_db[i] - 20.0 * mag.log10()).abs() < 1e-14,
            "ω = {wi}: {} dB vs {}",
            b.magnitude_db[i],
            20.0 * mag.log10()
        );
        assert!(
            (b.phase_deg[i] - ph).abs() < 2e-15,
            "ω = {wi}: {}° vs {ph}°",
            b.phase_deg[i]
        );
        let h = g.freq_response(wi)[(0, 0)];
        assert!(
            (h.norm() - mag).abs() < 1e-15,
            "ω = {wi}: |G| {} vs {mag}",
            h.norm()
        );
    }
}

#[test]
fn l1_norm_of_a_first_order_system_is_its_dc_gain() {
    let (k, a) = (3.0, 2.0);
    let v = first_order(k, a).l1_norm().unwrap();
    assert!(((v - k / a) / (k / a)).abs() < 3e-8, "{v} vs {}", k / a);
    // Fast and slow poles, negative gain.
    let v = first_order(-0.7, 40.0).l1_norm().unwrap();
    assert!(((v - 0.7 / 40.0) / (0.7 / 40.0)).abs() < 3e-8, "{v}");
    let v = first_order(1.0, 0.01).l1_norm().unwrap();
    assert!(((v - 100.0) / 100.0).abs() < 3e-8, "{v}");
}

/// ∫₀^∞ |k ωn²/ωd e^{−ζωn t} sin(ωd t)| dt, the closed-form impulse response integrated
/// numerically: composite Simpson with 4000 steps on each half-period [kπ/ωd, (k+1)π/ωd]
/// (the response has one sign there, so the rule keeps its order), summed until the
/// envelope is below 1e−14.
fn reference_l1_second_order(k: f64, wn: f64, z: f64) -> f64 {
    let wd = wn * (1.0 - z * z).sqrt();
    let h_of = |t: f64| (k * wn * wn / wd * (-z * wn * t).exp() * (wd * t).sin()).abs();
    let half = std::f64::consts::PI / wd;
    let n = 4000;
    let dt = half / n as f64;
    let mut total = 0.0;
    let mut k0 = 0usize;
    while (-z * wn * half * k0 as f64).exp() > 1e-14 {
        let t0 = half * k0 as f64;
        let mut s = h_of(t0) + h_of(t0 + half);
        for i in 1..n {
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * h_of(t0 + dt * i as f64);
        }
        total += s * dt / 3.0;
        k0 += 1;
    }
    total
}

/// The same integral in closed form: each half-period contributes
/// e^{−a kπ/b} · b (1 + q)/(a² + b²) · k ωn²/b with a = ζωn, b = ωd, q = e^{−aπ/b}, a
/// geometric series.
fn closed_form_l1_second_order(k: f64, wn: f64, z: f64) -> f64 {
    let (a, b) = (z * wn, wn * (1.0 - z * z).sqrt());
    let q = (-a * std::f64::consts::PI / b).exp();
    k * wn * wn / b * b * (1.0 + q) / (a * a + b * b) / (1.0 - q)
}

#[test]
fn l1_norm_of_an_underdamped_second_order_system() {
    for (k, wn, z) in [(1.0, 2.0, 0.1), (2.5, 0.7, 0.3), (1.0, 5.0, 0.05)] {
        let want = reference_l1_second_order(k, wn, z);
        let exact = closed_form_l1_second_order(k, wn, z);
        // Simpson against the closed form: measured 8e-15 at most.
        assert!(((want - exact) / exact).abs() < 4e-14, "{want} vs {exact}");
        let got = second_order(k, wn, z, 0.0).l1_norm().unwrap();
        assert!(
            ((got - want) / want).abs() < 3e-8,
            "k {k} ωn {wn} ζ {z}: {got} vs {want}"
        );
        // The L1 norm exceeds the DC gain (the impulse response changes sign).
        assert!(got > k * 1.05);
        // A feedthrough adds |D|.
        let with_d = second_order(k, wn, z, -0.4).l1_norm().unwrap();
        assert!(
            ((with_d - (want + 0.4)) / (want + 0.4)).abs() < 3e-8,
            "with D: {with_d} vs {}",
            want + 0.4
        );
    }
    // Two outputs: the norm is the larger row; rows on their own.
    let g = second_order(1.0, 2.0, 0.1, 0.0);
    let two = StateSpace::new(
        g.a.clone(),
        g.b.clone(),
        DMatrix::from_row_slice(2, 2, &[4.0, 0.0, 8.0, 0.0]),
        DMatrix::from_row_slice(2, 1, &[0.0, 0.5]),
    )
    .unwrap();
    let r0 = two.l1_norm_output(0).unwrap();
    let r1 = two.l1_norm_output(1).unwrap();
    let want = reference_l1_second_order(1.0, 2.0, 0.1);
    assert!(((r0 - want) / want).abs() < 3e-8, "{r0} vs {want}");
    assert!(((r1 - (2.0 * want + 0.5)) / r1).abs() < 3e-8, "{r1}");
    assert!((two.l1_norm().unwrap() - r1).abs() < 1e-12);
    assert!(two.l1_norm_output(2).is_err());
}

#[test]
fn matched_attenuation_of_the_default_filter() {
    // math.md 4: |1 − C(jω)| = ω/√(ω² + 4). The quoted figures are rounded to 0.1 dB (0.5 dB
    // for −36.5).
    let cfg = L1Config::default();
    for (w, want) in [(0.01, -46.0), (0.03, -36.5), (0.1, -26.0), (1.0, -7.0)] {
        let got = attenuation_db(&cfg, w);
        assert!((got - want).abs() < 0.05, "ω = {w}: {got} dB vs {want}");
        let exact = 20.0 * (w / (w * w + 4.0f64).sqrt()).log10();
        // Measured 8.9e-16 at most.
        assert!((got - exact).abs() < 4e-15, "ω = {w}: {got} vs {exact}");
    }
    // The ratio G1/H_xm at the output is 1 − C: G1's output Bode minus H_m's.
    let d = designs("paper-literal");
    let maps = plane_maps(&d.l1.1).unwrap();
    for w in [0.01, 0.1, 1.0] {
        let g1 = maps.g1.freq_response(w)[(2, 0)].norm();
        let hm = maps.h_xm.freq_response(w)[(2, 0)].norm();
        // Measured 3.6e-15 dB at most.
        let d = 20.0 * (g1 / hm).log10() - attenuation_db(&cfg, w);
        assert!(d.abs() < 1.5e-14, "ω = {w}: {d:e} dB");
    }
}

#[test]
fn reference_path_gain_on_both_planes() {
    for preset in ["paper-literal", "paper-corrected"] {
        for (name, d) in planes(preset) {
            let maps = plane_maps(&d).unwrap();
            let out = d.output;
            // Measured |Gd(0) − 1| ≤ 7.8e-16 (and a real Gd(0)); |Gd(j1e-6)| − 1 ≤ 5.7e-11.
            let dc = maps.gd.freq_response(0.0)[(out, 0)];
            assert!(
                (dc.re - 1.0).abs() < 4e-15 && dc.im == 0.0,
                "{preset} {name}: Gd(0) = {dc}"
            );
            let dc_small = maps.gd.freq_response(1e-6)[(out, 0)].norm();
            assert!(
                (dc_small - 1.0).abs() < 2e-10,
                "{preset} {name}: {dc_small}"
            );
            if preset == "paper-literal" {
                let g = maps.gd.freq_response(0.01)[(out, 0)].norm();
                // Independent value from math.md's rounded test vectors: c Gd = C(s) H_m(s) K_g
                // with H_m(s) = Π(1 − s/zᵢ)/Π(1 − s/pᵢ) (unit DC gain), zeros of ζ/δs or ψ/δr,
                // poles eig(A − BK) of math.md 2.
                let (zeros, poles): (Vec<Complex<f64>>, Vec<Complex<f64>>) = match name {
                    "vertical" => (
                        vec![c(0.098, 0.657), c(0.098, -0.657)],
                        vec![
                            c(-0.5210, 0.0),
                            c(-0.2396, 1.2242),
                            c(-0.2396, -1.2242),
                            c(-0.0966, 0.0),
                        ],
                    ),
                    _ => (
                        vec![c(-0.515, 0.0)],
                        vec![c(-10.3016, 0.0), c(-0.6568, 0.0), c(-0.2994, 0.0)],
                    ),
                };
                let s = c(0.0, 0.01);
                let mut want = c(2.0, 0.0) / (s + 2.0);
                for z in &zeros {
                    want *= c(1.0, 0.0) - s / z;
                }
                for p in &poles {
                    want /= c(1.0, 0.0) - s / p;
                }
                // Measured 4.8e-6 (vertical) and 5.6e-8 (horizontal) from the rounded vectors.
                assert!(
                    (g - want.norm()).abs() < 2e-5,
                    "{name}: |Gd(j0.01)| = {g}, from the test vectors {}",
                    want.norm()
                );
                // math.md 4: |Gd(j0.01)| ≈ 0.994 in the vertical plane (slowest closed-loop
                // pole −0.0966; measured 0.99434) and 0.9995 in the horizontal plane (slowest
                // pole −0.2994; measured 0.999502; an earlier version of the design note
                // quoted 0.994 for both). Tolerances: the rounding of the figures.
                match name {
                    "vertical" => assert!((g - 0.994).abs() < 5e-4, "{name}: {g}"),
                    _ => assert!((g - 0.9995).abs() < 5e-5 && g < 1.0, "{name}: {g}"),
                }
            }
        }
    }
}

fn check_analysis(a: &PlaneAnalysis, preset: &str) {
    let norms = [
        a.l1_norm_g_m,
        a.l1_norm_g2,
        a.l1_norm_hm_1_minus_c,
        a.l1_norm_hum_1_minus_c,
        a.l1_norm_gd,
        a.l1_norm_gd_output,
        a.l1_norm_g_um_implemented,
    ];
    for v in norms {
        assert!(v.is_finite() && v > 0.0, "{preset} {}: {a:?}", a.plane);
    }
    // The output rows are part of the state-level norms.
    assert!(a.l1_norm_hm_1_minus_c <= a.l1_norm_g_m + 1e-12);
    assert!(a.l1_norm_hum_1_minus_c <= a.l1_norm_g2 + 1e-12);
    // The reference path has unit DC gain, so its L1 norm is at least 1 (less the numerical
    // norm's 9e-9 deficit; measured 1 − 6.3e-10 where Gd is monotone).
    assert!(a.l1_norm_gd_output >= 1.0 - 3e-8, "{}", a.l1_norm_gd_output);
    // Measured 7.8e-16 at most.
    assert!((a.gd_dc_gain - 1.0).abs() < 4e-15, "{}", a.gd_dc_gain);
}

#[test]
fn plane_analyses_on_both_presets() {
    for preset in ["paper-literal", "paper-corrected"] {
        for (name, d) in planes(preset) {
            let (a, cols) = analyze_plane(&d, name, (0.0, 0.0)).unwrap();
            check_analysis(&a, preset);
            assert_eq!(a.plane, name);
            assert_eq!(a.output_index, d.output);
            match name {
                "vertical" => {
                    assert!(
                        a.l1_norm_g_um.is_none(),
                        "{preset}: ζ/δs is non-minimum-phase"
                    );
                    assert!(a.g_um_note.contains("non-minimum-phase"));
                    assert!(a.g_um_note.contains("static"));
                    assert!(a.stability.note.contains("G2"));
                }
                _ => {
                    let g = a.l1_norm_g_um.unwrap();
                    assert!(g.is_finite() && g > 0.0);
                    assert!((g - a.l1_norm_g_um_implemented).abs() < 1e-12);
                }
            }
            // L = (0, 0): the condition holds trivially.
            assert_eq!(a.stability.lhs, 0.0);
            assert!(a.stability.satisfied);
            // Huge L: it does not.
            let (big, _) = analyze_plane(&d, name, (1e6, 1e6)).unwrap();
            assert!(!big.stability.satisfied && big.stability.lhs > 1.0);
            let g_u = big.l1_norm_g_um.unwrap_or(big.l1_norm_g2);
            let lhs = big.l1_norm_g_m * 1e6 + g_u * 1e6;
            // Measured exact.
            assert!((big.stability.lhs - lhs).abs() <= 4.0 * f64::EPSILON * lhs);
            // Small L: L_m < 1/(2‖G_m‖) and L_um < 1/(2‖G_u‖) satisfy it.
            let small = (0.49 / a.l1_norm_g_m, 0.49 / g_u);
            let ok = stability_check(a.l1_norm_g_m, g_u, small, String::new());
            // Measured 1.1e-16 from 0.98.
            assert!(ok.satisfied && (ok.lhs - 0.98).abs() < 4.0 * f64::EPSILON);

            // The Bode table.
            let n_un = d.b_um.ncols();
            assert_eq!(cols.len(), 1 + 2 * (2 + n_un));
            assert_eq!(cols[0].0, "w_radps");
            assert_eq!(
                a.bode_csv_columns,
                cols.iter().map(|c| c.0.clone()).collect::<Vec<_>>()
            );
            for want in [
                "g1_mag_db",
                "g1_phase_deg",
                "g2_1_mag_db",
                "gd_mag_db",
                "gd_phase_deg",
            ] {
                assert!(a.bode_csv_columns.iter().any(|c| c == want), "{want}");
            }
            assert!(a.bode_csv_columns.contains(&format!("g2_{n_un}_phase_deg")));
            let w = &cols[0].1;
            assert_eq!(w, &logspace(1e-3, 1e2, 200));
            for (cname, c) in &cols {
                assert_eq!(c.len(), 200, "{cname}");
                assert!(c.iter().all(|v| v.is_finite()), "{preset} {name} {cname}");
            }
            // Gd's magnitude at the lowest frequency is ≈ 0 dB (measured −5.0e-4 dB at most).
            let gd = &cols.iter().find(|c| c.0 == "gd_mag_db").unwrap().1;
            assert!(gd[0].abs() < 1e-3, "{preset} {name}: {}", gd[0]);
            // G1 at the output rolls up at +20 dB/decade at low frequency (1 − C ≈ s/ω):
            // measured 19.950 (literal vertical) to 19.998 dB/decade.
            let g1 = &cols.iter().find(|c| c.0 == "g1_mag_db").unwrap().1;
            let slope = (g1[40] - g1[0]) / (w[40] / w[0]).log10();
            assert!(
                (slope - 20.0).abs() < 0.1,
                "{preset} {name}: {slope} dB/dec"
            );
            // Serialisable.
            let json = serde_json::to_string(&a).unwrap();
            assert!(json.contains("l1_norm_g_m"));
        }
    }
}

#[test]
fn second_order_filter_and_mirrored_variant() {
    use xrudder::design::l1::NmpPolicy;
    use xrudder::evaluate::analysis::{filter_ss, one_minus_filter_ss};
    let cfg = L1Config {
        filter_order: 2,
        nmp: NmpPolicy::Mirror,
        ..L1Config::default()
    };
    // C(s) = ω²/(s² + 2ζωs + ω²) and 1 − C(s) = (s² + 2ζωs)/(s² + 2ζωs + ω²), evaluated
    // here from the formulas (ω = 2, ζ = 1/√2); measured 1.1e-16 apart at most.
    let (cf, omc) = (filter_ss(&cfg).unwrap(), one_minus_filter_ss(&cfg).unwrap());
    let (wc, z) = (cfg.bandwidth_radps, cfg.filter_damping);
    for w in [0.01, 0.5, 2.0, 30.0] {
        let s = c(0.0, w);
        let den = s * s + s * (2.0 * z * wc) + wc * wc;
        let c_want = c(wc * wc, 0.0) / den;
        let omc_want = (s * s + s * (2.0 * z * wc)) / den;
        let g = omc.freq_response(w)[(0, 0)];
        assert!(
            (g - omc_want).norm() < 5e-16,
            "ω = {w}: 1 − C {g} vs {omc_want}"
        );
        assert!(
            (cf.freq_response(w)[(0, 0)] - c_want).norm() < 5e-16,
            "ω = {w}: C vs {c_want}"
        );
        assert!((20.0 * g.norm().log10() - attenuation_db(&cfg, w)).abs() < 1e-14);
    }
    // Still 20 dB/decade at low frequency: 1 − C(s) ≈ 2ζ s/ω (one zero at the origin);
    // measured 5.4e-5 dB/decade off.
    let slope = attenuation_db(&cfg, 0.01) - attenuation_db(&cfg, 0.001);
    assert!((slope - 20.0).abs() < 2e-4, "{slope} dB/decade");
    let d = designs_with("paper-corrected", &cfg);
    let (av, _) = analyze_plane(&d.l1.0, "vertical", (0.0, 0.0)).unwrap();
    let (ah, _) = analyze_plane(&d.l1.1, "horizontal", (0.0, 0.0)).unwrap();
    assert!(av.l1_norm_g_um.is_none() && av.g_um_note.contains("mirrored"));
    assert!(av.l1_norm_g_um_implemented.is_finite() && av.l1_norm_g_um_implemented > 0.0);
    assert!(ah.l1_norm_g_um.is_some());
    assert!(av.l1_norm_gd_output >= 1.0 - 1e-6 && ah.l1_norm_gd_output >= 1.0 - 1e-6);
}

/// Brute force: trapezoid on |c e^{At} B_j| with step `dt` up to `t_end`, plus |D|
/// (plain loops over the sampled response, one output row).
fn brute_l1_row(g: &StateSpace, row: usize, dt: f64, t_end: f64) -> f64 {
    let n = g.a.nrows();
    let e = (&g.a * dt).exp();
    let c: Vec<f64> = (0..n).map(|k| g.c[(row, k)]).collect();
    let mut total = 0.0;
    for j in 0..g.b.ncols() {
        let mut x: Vec<f64> = (0..n).map(|k| g.b[(k, j)]).collect();
        let mut next = vec![0.0; n];
        let out = |x: &[f64]| x.iter().zip(&c).map(|(a, b)| a * b).sum::<f64>().abs();
        let mut y0 = out(&x);
        let mut s = 0.0;
        for _ in 0..(t_end / dt) as usize {
            for (i, v) in next.iter_mut().enumerate() {
                *v = (0..n).map(|k| e[(i, k)] * x[k]).sum();
            }
            std::mem::swap(&mut x, &mut next);
            let y1 = out(&x);
            s += 0.5 * dt * (y0 + y1);
            y0 = y1;
        }
        total += s + g.d[(row, j)].abs();
    }
    total
}

#[test]
fn plane_norms_agree_with_a_brute_force_quadrature() {
    for (name, d) in planes("paper-literal") {
        let maps = plane_maps(&d).unwrap();
        for (what, g) in [("G1", &maps.g1), ("G2", &maps.g2), ("Gd", &maps.gd)] {
            let got = g.l1_norm_output(d.output).unwrap();
            let want = brute_l1_row(g, d.output, 2e-3, 320.0);
            assert!(
                ((got - want) / want).abs() < 2e-5,
                "{name} {what}: {got} vs brute force {want}"
            );
        }
    }
}
