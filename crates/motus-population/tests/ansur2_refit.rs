//! The shipped regressions are the least-squares fit to the survey: refitting from the
//! files gives the same table, and the survey's summary agrees with its README.

mod common;

use motus_population::ansur::{read_survey, Sex, MEASURES};
use motus_population::regression::{percentile, Regressions};

#[test]
fn the_shipped_table_is_the_fit_to_the_survey() {
    let dir = common::ansur2_dir();
    let male = read_survey(&dir, Sex::Male).unwrap();
    let female = read_survey(&dir, Sex::Female).unwrap();
    assert_eq!((male.len(), female.len()), (4082, 1986));
    let fit = Regressions::fit(&male, &female).unwrap();
    let shipped = Regressions::shipped();
    for sex in Sex::BOTH {
        let (a, b) = (fit.sex(sex), shipped.sex(sex));
        assert_eq!(a.subjects, b.subjects);
        for (x, y) in a.stature_percentiles.iter().zip(&b.stature_percentiles) {
            assert!(
                (x - y).abs() < 1e-12,
                "{sex:?} stature percentile {x} vs {y}"
            );
        }
        for m in MEASURES {
            let (x, y) = (a.measure(m.name), b.measure(m.name));
            for (u, v) in [
                (x.intercept, y.intercept),
                (x.stature, y.stature),
                (x.mass, y.mass),
                (x.residual_sd, y.residual_sd),
                (x.p5, y.p5),
                (x.p95, y.p95),
            ] {
                assert!(
                    (u - v).abs() <= 1e-12 * (1.0 + u.abs()),
                    "{sex:?} {}: {u} vs {v}",
                    m.name
                );
            }
        }
    }
}

#[test]
fn the_survey_matches_its_readme_and_the_fits_explain_the_lengths() {
    let dir = common::ansur2_dir();
    // README: male stature 175.6 +- 6.9 cm (P5/P95 164.8 / 187.0), mass 85.5 kg;
    // female 162.8 +- 6.4 cm (152.5 / 174.0), 67.8 kg.
    for (sex, mean_h, p5, p95, mean_m) in [
        (Sex::Male, 1.756, 1.648, 1.870, 85.5),
        (Sex::Female, 1.628, 1.525, 1.740, 67.8),
    ] {
        let s = read_survey(&dir, sex).unwrap();
        let h: Vec<f64> = s.iter().map(|x| x.stature).collect();
        let n = h.len() as f64;
        assert!(
            (h.iter().sum::<f64>() / n - mean_h).abs() < 0.0006,
            "{sex:?}"
        );
        assert!((percentile(&h, 5.0) - p5).abs() < 0.0006, "{sex:?}");
        assert!((percentile(&h, 95.0) - p95).abs() < 0.0006, "{sex:?}");
        assert!((s.iter().map(|x| x.mass).sum::<f64>() / n - mean_m).abs() < 0.06);
    }
    // Long bones follow stature closely; every fit explains a good part of its measure.
    let t = Regressions::shipped();
    for sex in Sex::BOTH {
        for m in ["upper_arm", "forearm", "thigh", "shank"] {
            assert!(t.sex(sex).measure(m).r_squared > 0.45, "{sex:?} {m}");
        }
        for m in MEASURES {
            let f = t.sex(sex).measure(m.name);
            assert!(
                f.r_squared > 0.15 && f.stature > 0.0,
                "{sex:?} {}: {f:?}",
                m.name
            );
        }
    }
}
