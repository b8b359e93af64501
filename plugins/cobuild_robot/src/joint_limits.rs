//! MoveIt's `joint_limits.yaml`: per joint, `max_velocity`,
//! `max_acceleration` and `min_position`/`max_position`, each where its
//! `has_…_limits` flag says so (unit tags such as `!degrees` read as xacro
//! reads them). Given for a description, they override its URDF limits, and
//! the trajectory timing uses the accelerations.

use std::path::{Path, PathBuf};

/// One joint's limits as the file gives them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointLimit {
    pub position: Option<(f64, f64)>,
    pub velocity: Option<f64>,
    pub acceleration: Option<f64>,
}

/// A `joint_limits.yaml`.
#[derive(Clone, Debug, Default)]
pub struct JointLimits {
    pub source: PathBuf,
    pub joints: Vec<(String, JointLimit)>,
}

impl JointLimits {
    /// Reads the file; errors name it and the joint.
    pub fn read(path: &Path) -> Result<JointLimits, String> {
        let err = |m: String| format!("{}: {m}", path.display());
        let doc = crate::xacro::read_yaml(path).map_err(err)?;
        let section = doc.get("joint_limits").ok_or_else(|| err("no joint_limits: section".into()))?;
        let mut joints = Vec::new();
        for (name, j) in section.entries().ok_or_else(|| err("joint_limits: is not a mapping".into()))? {
            let flag = |k: &str| j.get(k).is_some_and(|v| v.truthy());
            let num = |k: &str| -> Result<Option<f64>, String> {
                match j.get(k) {
                    None => Ok(None),
                    Some(v) => v
                        .number()
                        .filter(|x| x.is_finite())
                        .map(Some)
                        .ok_or_else(|| err(format!("joint {name}: {k} is not a number"))),
                }
            };
            let mut limit = JointLimit::default();
            if flag("has_velocity_limits") {
                limit.velocity = Some(positive(num("max_velocity")?, &name, "max_velocity").map_err(err)?);
            }
            if flag("has_acceleration_limits") {
                limit.acceleration =
                    Some(positive(num("max_acceleration")?, &name, "max_acceleration").map_err(err)?);
            }
            if flag("has_position_limits") {
                if let (Some(lo), Some(hi)) = (num("min_position")?, num("max_position")?) {
                    if lo > hi {
                        return Err(err(format!("joint {name}: min_position {lo} is above max_position {hi}")));
                    }
                    limit.position = Some((lo, hi));
                }
            }
            joints.push((name, limit));
        }
        Ok(JointLimits { source: path.to_path_buf(), joints })
    }
}

fn positive(v: Option<f64>, joint: &str, key: &str) -> Result<f64, String> {
    match v {
        Some(x) if x > 0.0 => Ok(x),
        Some(x) => Err(format!("joint {joint}: {key} {x} is not above zero")),
        None => Err(format!("joint {joint}: its has_ flag is set but {key} is missing")),
    }
}
