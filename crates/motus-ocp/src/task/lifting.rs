//! `[lifting]`: a task that is a lift, with the settings the revised NIOSH lifting
//! equation needs beyond the predicted motion (motus-report's `ergonomics` computes
//! it), and their validation.

use motus_model::{ExternalForce, Model};
use serde::Deserialize;

/// Coupling of the hands to the object, revised NIOSH lifting equation (Waters et al.
/// 1993, Table 7 of the Applications Manual).
#[derive(Debug, Clone, Copy, Deserialize, serde::Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Coupling {
    Good,
    Fair,
    Poor,
}

/// How long the lifting goes on: short (at most 1 h), moderate (1 to 2 h), long (2 to
/// 8 h), the work durations of the NIOSH frequency multiplier table.
#[derive(Debug, Clone, Copy, Deserialize, serde::Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum LiftDuration {
    Short,
    Moderate,
    Long,
}

/// `[lifting]`: the task is a lift, to be rated by the revised NIOSH lifting equation
/// (motus-report's `ergonomics`). The hand locations at origin and destination come
/// from the predicted motion.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LiftingSpec {
    /// Lifts per minute.
    pub frequency: f64,
    pub duration: LiftDuration,
    pub coupling: Coupling,
    /// Mass of the object, kg; default: the task's loads' downward forces / 9.81.
    #[serde(default)]
    pub load_mass: Option<f64>,
    /// Points whose mid-point is where the hands hold the object; default `r_hand` and
    /// `l_hand`.
    #[serde(default)]
    pub hands: Option<Vec<String>>,
    /// Points whose mid-point on the floor the horizontal distance is measured from
    /// (the ankles); default `r_ankle` and `l_ankle` when the model has them, else the
    /// world origin.
    #[serde(default)]
    pub feet: Option<Vec<String>>,
    /// World z of the floor, m (for models whose world origin is not on the floor, such
    /// as `upper_body`, whose origin is at the hips); default 0.
    #[serde(default)]
    pub floor_z: f64,
}

/// Checks a task's `[lifting]` table against its model and loads; the error is the key
/// (under `lifting`) and what is wrong.
pub fn check_lifting(
    l: &LiftingSpec,
    model: &Model,
    loads: &[ExternalForce],
) -> Result<(), (String, String)> {
    let err = |k: &str, m: String| Err((format!("lifting.{k}"), m));
    if !(l.frequency.is_finite() && l.frequency > 0.0) {
        return err(
            "frequency",
            format!(
                "must be a positive number of lifts per minute, got {}",
                l.frequency
            ),
        );
    }
    match l.load_mass {
        Some(m) if !(m.is_finite() && m > 0.0) => {
            return err(
                "load_mass",
                format!("must be a positive mass in kg, got {m}"),
            );
        }
        None if !loads.iter().any(|f| f.force[2] < 0.0) => {
            return err(
                "load_mass",
                "the task has no downward loads to take the object's mass from: give load_mass (kg)".into(),
            );
        }
        _ => {}
    }
    if !l.floor_z.is_finite() {
        return err(
            "floor_z",
            format!("must be a finite height in m, got {}", l.floor_z),
        );
    }
    for (key, list) in [("hands", &l.hands), ("feet", &l.feet)] {
        if let Some(list) = list {
            if list.is_empty() {
                return err(key, "must name at least one point".into());
            }
            for p in list {
                if model.point_index(p).is_none() {
                    return err(key, format!("unknown point `{p}`"));
                }
            }
        }
    }
    if l.hands.is_none()
        && ["r_hand", "l_hand"]
            .iter()
            .any(|p| model.point_index(p).is_none())
    {
        return err(
            "hands",
            "the model has no points `r_hand` and `l_hand`: name the hand points".into(),
        );
    }
    Ok(())
}
