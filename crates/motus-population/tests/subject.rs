//! Subject models: total mass, percentile subjects against the survey's percentiles,
//! measured subjects against their own dimensions, and bad input.

mod common;

use motus_model::dynamics::{check_mass_matrix, forward_kinematics, point_position};
use motus_model::Data;
use motus_population::ansur::{find_subject, read_survey, Sex};
use motus_population::regression::Regressions;
use motus_population::{subject_model, Body, Person, PopulationError};

fn total_mass(m: &motus_model::Model) -> f64 {
    m.links.iter().map(|l| l.mass).sum()
}

/// De Leva (1996) Table 4, % of body mass: the upper body's segments (head, trunk,
/// two arms) of each sex; the female column adds up to 99.99.
const UPPER_BODY_PERCENT: [(Sex, f64); 2] = [
    (
        Sex::Male,
        6.94 + 15.96 + 16.33 + 11.17 + 2.0 * (2.71 + 1.62 + 0.61),
    ),
    (
        Sex::Female,
        (6.68 + 15.45 + 14.65 + 12.47 + 2.0 * (2.55 + 1.38 + 0.56)) / 0.9999,
    ),
];

#[test]
fn the_total_mass_is_the_requested_mass() {
    for (sex, h, m) in [
        (Sex::Male, 1.83, 97.0),
        (Sex::Female, 1.58, 54.5),
        (Sex::Female, 1.70, 80.0),
    ] {
        let wb = subject_model(&Person::new(sex, h, m), Body::WholeBody).unwrap();
        assert!(
            (total_mass(&wb.model) - m).abs() < 1e-9 * m,
            "{sex:?}: {}",
            total_mass(&wb.model)
        );
        let ub = subject_model(&Person::new(sex, h, m), Body::UpperBody).unwrap();
        let pct = UPPER_BODY_PERCENT.iter().find(|p| p.0 == sex).unwrap().1;
        assert!(
            (total_mass(&ub.model) - m * pct / 100.0).abs() < 1e-9 * m,
            "{sex:?}"
        );
        for model in [&wb.model, &ub.model] {
            check_mass_matrix(model, &model.q_natural()).unwrap();
        }
    }
}

#[test]
fn percentile_subjects_lie_within_one_residual_sd_of_the_survey_percentiles() {
    let table = Regressions::shipped();
    for (sex, p) in [(Sex::Female, 5.0), (Sex::Male, 95.0)] {
        let person = Person::at_percentiles(sex, p, p).unwrap();
        for body in [Body::UpperBody, Body::WholeBody] {
            let s = subject_model(&person, body).unwrap();
            assert!(s.measures.len() >= if body == Body::WholeBody { 9 } else { 6 });
            for m in &s.measures {
                let fit = table.sex(sex).measure(&m.measure);
                let survey = if p < 50.0 { fit.p5 } else { fit.p95 };
                // Vertex above C7 follows stature and mass least (R^2 0.30 for men): at
                // the 95th percentile of both the regression stays 1.33 residual SDs
                // below the survey's 95th percentile of the measure (docs/populations.md).
                let sds = if m.measure == "head_neck" { 1.4 } else { 1.0 };
                assert!(
                    (m.modelled - survey).abs() <= sds * fit.residual_sd,
                    "{sex:?} P{p} {body:?} {}: model {:.4} m, survey P{p} {:.4} m, residual SD {:.4}",
                    m.measure, m.modelled, survey, fit.residual_sd
                );
                assert!((m.modelled - m.target).abs() < 1e-9, "{}", m.measure);
            }
        }
    }
}

#[test]
fn a_measured_subject_reproduces_their_dimensions() {
    let dir = common::ansur2_dir();
    for sex in Sex::BOTH {
        let survey = read_survey(&dir, sex).unwrap();
        for subject in [
            &survey[0],
            &survey[survey.len() / 2],
            &survey[survey.len() - 1],
        ] {
            let found = find_subject(&dir, subject.id, Some(sex)).unwrap();
            assert_eq!(&found, subject);
            for body in [Body::UpperBody, Body::WholeBody] {
                let s = subject_model(&Person::measured(subject), body).unwrap();
                for m in &s.measures {
                    let k = motus_population::ansur::measure_index(&m.measure).unwrap();
                    assert!(
                        (m.modelled - subject.measures[k]).abs() < 1e-9,
                        "subject {} {}: {} vs {}",
                        subject.id,
                        m.measure,
                        m.modelled,
                        subject.measures[k]
                    );
                }
                assert!((s.spec.reference_mass.unwrap() - subject.mass).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn whole_body_subjects_stand_on_the_floor_and_scale_their_legs() {
    for person in [
        Person::new(Sex::Male, 1.95, 110.0),
        Person::at_percentiles(Sex::Female, 5.0, 5.0).unwrap(),
    ] {
        let s = subject_model(&person, Body::WholeBody).unwrap();
        let m = &s.model;
        let mut data = Data::<f64>::new(m);
        forward_kinematics(m, &mut data, &vec![0.0; m.dof()]);
        let at = |name: &str| {
            let p = &m.points[m.point_index(name).unwrap()];
            point_position(&data, p.link, &p.position).0
        };
        let z = |name: &str| at(name)[2];
        let lowest = ["r_heel", "l_heel", "r_mt1", "l_mt5"]
            .map(z)
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        assert!(lowest.abs() < 1e-12, "{lowest}");
        let (h, k) = (at("r_hip"), at("r_knee"));
        let thigh = ((h[0] - k[0]).powi(2) + (h[1] - k[1]).powi(2) + (h[2] - k[2]).powi(2)).sqrt();
        let target = s
            .measures
            .iter()
            .find(|x| x.measure == "thigh")
            .unwrap()
            .target;
        assert!(
            (thigh - target).abs() < 1e-9,
            "thigh {thigh} target {target}: {:?}",
            s.measures
        );
        // The model file round-trips: what `motus subject` writes loads as the same model.
        let text = s.to_toml();
        let spec = motus_model::file::parse_model_spec(&text, false, "subject.toml").unwrap();
        let again = motus_model::file::build_model(&spec, "subject.toml").unwrap();
        assert_eq!(again.dof(), m.dof());
        assert!((total_mass(&again) - person.mass).abs() < 1e-9);
    }
}

#[test]
fn impossible_people_are_refused_with_the_key() {
    let e = subject_model(&Person::new(Sex::Male, 0.5, 70.0), Body::UpperBody).unwrap_err();
    assert!(
        matches!(&e, PopulationError::Invalid { key, .. } if key == "stature"),
        "{e}"
    );
    let e = subject_model(&Person::new(Sex::Male, 1.7, f64::NAN), Body::UpperBody).unwrap_err();
    assert!(e.to_string().contains("`mass`"), "{e}");
    let e = Person::at_percentiles(Sex::Female, 0.0, 50.0).unwrap_err();
    assert!(
        e.to_string()
            .contains("`stature_percentile`: must be between 1 and 99"),
        "{e}"
    );
    let e = find_subject(&common::ansur2_dir(), 1, None).unwrap_err();
    assert!(
        e.to_string().contains("no ANSUR II subject has the id 1"),
        "{e}"
    );
}

/// The same person gives the same model to the last bit, however the maps inside are
/// seeded (each HashMap has its own random seed, so 20 builds in one process see
/// different iteration orders): batch shards in separate processes depend on it.
#[test]
fn the_same_person_gives_the_same_model_to_the_last_bit() {
    for body in [Body::UpperBody, Body::WholeBody] {
        let person = Person::at_percentiles(Sex::Female, 5.0, 5.0).unwrap();
        let first = subject_model(&person, body).unwrap().to_toml();
        for _ in 0..20 {
            assert_eq!(subject_model(&person, body).unwrap().to_toml(), first);
        }
    }
}
