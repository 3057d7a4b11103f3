//! L1 and MRAC design against the test vectors of math.md 3.4 (literal Table 1, Bryson LQR,
//! Ts = 0.1 s) and design invariants.
//!
//! The test vectors are quoted to 4–6 decimals; each tolerance is twice the rounding of the
//! quoted figure (the measured differences are all below that rounding).

mod common;

use common::assert_close as close;
use nalgebra::DMatrix;
use xrudder::design::l1::{design_l1_plane, BumChoice, FilterVariant, L1Config, NmpPolicy};
use xrudder::design::lqr::{design_lqr, LqrDesign};
use xrudder::design::mrac::{design_mrac_plane, MracConfig};
use xrudder::linalg::StateSpace;

fn lqr(preset: &str) -> LqrDesign {
    let v = common::paper_vehicle(Some(preset));
    design_lqr(&v, &v.controller).unwrap()
}

/// The continuous u2 filter of a design as one system.
fn u2_filter(l: &xrudder::design::l1::L1PlaneDesign) -> StateSpace {
    StateSpace::new(
        l.filter_a.clone(),
        l.filter_b.clone(),
        l.filter_c.clone(),
        l.filter_d.clone(),
    )
    .unwrap()
}

fn paper_cfg() -> L1Config {
    L1Config {
        bum: BumChoice::Paper,
        ..L1Config::default()
    }
}

#[test]
fn vertical_design_vectors_paper_bum() {
    let d = lqr("paper-literal");
    let l1 = design_l1_plane(&d.vertical, 3, &paper_cfg(), 0.1).unwrap();
    close(l1.k_g, -0.872665, 1e-6, "K_g");
    for (j, w) in [-0.67478, 0.44369, 0.19829, -0.17733].iter().enumerate() {
        close(l1.a_m[(0, j)], *w, 1e-5, "A_m row 1");
    }
    for (j, w) in [2.04065, 85.55086, -7.15663, -0.43943].iter().enumerate() {
        close(l1.adapt[(0, j)], *w, 1e-5, "adaptation gain row 1");
    }
    assert!(
        !l1.minimum_phase,
        "zeta/delta_s is non-minimum-phase (zeros {:?})",
        l1.zeros
    );
    assert_eq!(l1.variant, FilterVariant::Static);
    for (j, w) in [-10.2022, 8.4889, -11.3614].iter().enumerate() {
        close(l1.f0[j], *w, 1e-4, "static F0");
    }
    // math.md 1: literal zeros 0.098 ± 0.657j (measured 0.09816 ± 0.65741j).
    assert!(
        l1.zeros
            .iter()
            .any(|z| (z[0] - 0.098).abs() < 5e-4 && (z[1].abs() - 0.657).abs() < 5e-4),
        "{:?}",
        l1.zeros
    );
}

#[test]
fn vertical_static_gains_orthogonal_bum() {
    let d = lqr("paper-literal");
    let l1 = design_l1_plane(&d.vertical, 3, &L1Config::default(), 0.1).unwrap();
    for (j, w) in [13.1845, 8.4889, -11.3614].iter().enumerate() {
        close(l1.f0[j], *w, 1e-4, "orthogonal F0");
    }
    // B_mᵀ B_um = 0 and the columns are orthonormal, to rounding (measured 1.4e-17 and 0).
    let g = l1.b_um.transpose() * &l1.b_um;
    let (ortho, normal) = (
        (l1.b_m.transpose() * &l1.b_um).amax(),
        (g - DMatrix::identity(3, 3)).amax(),
    );
    assert!(normal < 4.0 * f64::EPSILON, "B_umᵀ B_um − I: {normal:e}");
    assert!(ortho < 7e-17, "B_mᵀ B_um: {ortho:e}");
}

#[test]
fn corrected_vertical_zero_is_the_tail_fin_zero() {
    let d = lqr("paper-corrected");
    let l1 = design_l1_plane(&d.vertical, 3, &L1Config::default(), 0.1).unwrap();
    // math.md 1: ζ/δs has the ordinary real tail-fin zero at +6.70 on paper-corrected
    // (measured 6.6978 + 0j).
    assert!(
        l1.zeros
            .iter()
            .any(|z| (z[0] - 6.70).abs() < 0.005 && z[1] == 0.0),
        "{:?}",
        l1.zeros
    );
    assert!(!l1.minimum_phase);
    assert!(l1.variant_reason.contains("non-minimum-phase"));
    // Mirrored variant: dynamic filter with the zero at −6.70, same DC gain as static.
    let cfg = L1Config {
        nmp: NmpPolicy::Mirror,
        ..L1Config::default()
    };
    let m = design_l1_plane(&d.vertical, 3, &cfg, 0.1).unwrap();
    assert_eq!(m.variant, FilterVariant::Mirrored);
    let s = design_l1_plane(&d.vertical, 3, &L1Config::default(), 0.1).unwrap();
    let dc = |l: &xrudder::design::l1::L1PlaneDesign| u2_filter(l).freq_response(0.0);
    let (hm, hs) = (dc(&m), dc(&s));
    assert_eq!(hm.shape(), hs.shape());
    // Measured differences up to 1.3e-15.
    for j in 0..hm.ncols() {
        assert!(
            (hm[(0, j)] - hs[(0, j)]).norm() < 5e-15,
            "DC gain of input {j}: {} vs {}",
            hm[(0, j)],
            hs[(0, j)]
        );
    }
    assert!(m.filter_ad.nrows() > s.filter_ad.nrows());
}

#[test]
fn horizontal_design_vectors_paper_bum() {
    let d = lqr("paper-literal");
    let l1 = design_l1_plane(&d.horizontal, 2, &paper_cfg(), 0.1).unwrap();
    close(l1.k_g, -0.833333, 1e-6, "K_g");
    let want = [
        [0.13701, 1.16302, -0.34335],
        [-9.74006, 0.8456, -0.01179],
        [-0.01297, -0.4111, -9.96781],
    ];
    for (i, row) in want.iter().enumerate() {
        for (j, w) in row.iter().enumerate() {
            close(l1.adapt[(i, j)], *w, 1e-5, "horizontal adaptation gain");
        }
    }
    assert!(l1.minimum_phase);
    assert_eq!(l1.variant, FilterVariant::Dynamic);
    // F block (states 1–2, inputs σ̂2 = columns 1–2), u2 = −(C-block + F-block).
    let a_f = [[-2.5148, 1.0], [-1.0296, 0.0]];
    let b_f = [[0.0, -3.7039], [-0.6719, -2.1531]];
    for i in 0..2 {
        for j in 0..2 {
            close(l1.filter_a[(1 + i, 1 + j)], a_f[i][j], 1e-4, "A_F");
            close(l1.filter_b[(1 + i, 1 + j)], b_f[i][j], 1e-4, "B_F");
        }
    }
    // The structural 1 and 0s of the observable realisation, to rounding.
    let eps4 = 4.0 * f64::EPSILON;
    close(-l1.filter_c[(0, 1)], 1.0, eps4, "C_F");
    close(-l1.filter_c[(0, 2)], 0.0, eps4, "C_F");
    close(-l1.filter_d[(0, 1)], 0.0, eps4, "D_F");
    close(-l1.filter_d[(0, 2)], -0.4236, 1e-4, "D_F");
}

#[test]
fn u2_filter_has_the_reference_path_k_g_c_at_dc_and_c_bandwidth() {
    let d = lqr("paper-corrected");
    for (plane, out) in [(&d.vertical, 3usize), (&d.horizontal, 2usize)] {
        let l1 = design_l1_plane(plane, out, &L1Config::default(), 0.1).unwrap();
        let n = plane.model.a.nrows();
        let h0 = u2_filter(&l1).freq_response(0.0);
        // u2 = −C[σ̂1 + … − K_g r]: DC gain −1 from σ̂1 and +K_g from r (measured exact).
        let eps4 = 4.0 * f64::EPSILON;
        assert!((h0[(0, 0)].re + 1.0).abs() < eps4, "σ̂1 DC {}", h0[(0, 0)]);
        assert!(
            (h0[(0, n)].re - l1.k_g).abs() < eps4 * l1.k_g.abs(),
            "r DC {}",
            h0[(0, n)]
        );
        // |C(j2)| = 1/√2 for the default ω = 2 (measured exact).
        let h2 = u2_filter(&l1).freq_response(2.0);
        assert!(
            (h2[(0, 0)].norm() - 0.5f64.sqrt()).abs() < eps4,
            "|C(j2)| {}",
            h2[(0, 0)].norm()
        );
        // One-step property of the law: e^{A_m Ts} x̃ + Φ [B_m B_um] σ̂ = 0 for σ̂ = adapt x̃.
        let mut bf = DMatrix::zeros(n, n);
        bf.set_column(0, &l1.b_m.column(0));
        for j in 0..n - 1 {
            bf.set_column(j + 1, &l1.b_um.column(j));
        }
        let resid = &l1.exp_am + &l1.phi * bf * &l1.adapt;
        // Measured 3.3e-16.
        assert!(resid.amax() < 1.5e-15, "one-step residual {}", resid.amax());
    }
}

#[test]
fn ts_005_designs_and_bad_parameters_are_refused() {
    let d = lqr("paper-corrected");
    let cfg = L1Config {
        ts_s: 0.05,
        ..L1Config::default()
    };
    let l1 = design_l1_plane(&d.horizontal, 2, &cfg, 0.1).unwrap();
    assert_eq!(l1.hold, 2);
    // The adaptation gain scales as 1/Ts: Φ(Ts)⁻¹ e^{A_m Ts} ≈ I/Ts for small Ts, so halving
    // Ts doubles it, to O(Ts ‖A_m‖) (measured ratio 2.0048).
    let l10 = design_l1_plane(&d.horizontal, 2, &L1Config::default(), 0.1).unwrap();
    let ratio = l1.adapt.amax() / l10.adapt.amax();
    assert!((ratio - 2.0).abs() < 0.02, "ratio {ratio}");
    for bad in [
        L1Config {
            ts_s: 0.03,
            ..L1Config::default()
        },
        L1Config {
            ts_s: 0.2,
            ..L1Config::default()
        },
        L1Config {
            bandwidth_radps: -1.0,
            ..L1Config::default()
        },
        L1Config {
            filter_order: 3,
            ..L1Config::default()
        },
    ] {
        assert!(
            design_l1_plane(&d.horizontal, 2, &bad, 0.1).is_err(),
            "{bad:?}"
        );
    }
}

#[test]
fn filter_bandwidth_outside_its_range_is_refused_by_the_design() {
    use xrudder::design::l1::{L1DesignError, BANDWIDTH_MAX_RADPS, BANDWIDTH_MIN_RADPS};
    let d = lqr("paper-corrected");
    // 1e40 made the matrix exponential run for ever, 1e80 gave NaN fin commands.
    for w in [
        0.0,
        9e-4,
        1.001e3,
        1e40,
        1e80,
        f64::INFINITY,
        f64::NAN,
        -2.0,
    ] {
        let cfg = L1Config {
            bandwidth_radps: w,
            ..L1Config::default()
        };
        match design_l1_plane(&d.vertical, 3, &cfg, 0.1) {
            Err(L1DesignError::Parameter(m)) => {
                assert!(
                    m.contains("filter bandwidth must be within [0.001, 1000]"),
                    "{w}: {m}"
                )
            }
            other => panic!("bandwidth {w}: expected a parameter error, got {other:?}"),
        }
    }
    for w in [BANDWIDTH_MIN_RADPS, 2.0, BANDWIDTH_MAX_RADPS] {
        let cfg = L1Config {
            bandwidth_radps: w,
            ..L1Config::default()
        };
        assert!(design_l1_plane(&d.vertical, 3, &cfg, 0.1).is_ok(), "{w}");
    }
}

#[test]
fn mrac_lyapunov_and_risk_report() {
    let d = lqr("paper-corrected");
    let step = 60f64.to_radians();
    let m = design_mrac_plane::<3>(&d.horizontal, 2, &MracConfig::default(), 0.1, step).unwrap();
    let res = m.a_m.transpose() * &m.p + &m.p * &m.a_m + DMatrix::identity(3, 3);
    // Measured 4.4e-16.
    assert!(res.amax() < 2e-15, "Lyapunov residual {}", res.amax());
    assert!(m.p.symmetric_eigenvalues().min() > 0.0);
    close(m.k_g, -0.833333, 1e-6, "MRAC K_g");
    assert!(m.risk.is_none(), "default Γ flagged: {:?}", m.risk);
    // Measured 1.0043: the default Γ adds 0.4 % of command activity over the LQR's.
    assert!(
        m.activity_ratio < 1.02,
        "default Γ activity {}",
        m.activity_ratio
    );
    // math.md 5: Γ ≈ 100 oscillates and Γ ≈ 1000 diverges at T = 0.1 s.
    for (g, word) in [(100.0, "oscillation"), (1000.0, "diverges")] {
        let hi = design_mrac_plane::<3>(
            &d.horizontal,
            2,
            &MracConfig {
                gamma: g,
                ..MracConfig::default()
            },
            0.1,
            step,
        )
        .unwrap();
        let r = hi
            .risk
            .unwrap_or_else(|| panic!("Γ = {g} not flagged (activity {})", hi.activity_ratio));
        assert!(r.contains(word), "Γ = {g}: {r}");
    }
}
