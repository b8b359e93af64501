//! The site's robots as the guard knows them ([`SiteRobot`]): each one's
//! name, how far it reaches ([`Reach`]) and what it may carry
//! ([`Carrier`]). On a site with several, the guard gives every task it
//! accepts to one of them ([`Proposal::robot`](crate::Proposal)): the one
//! the worker named, else the nearest of those that reach both ends of the
//! task and can carry the panel. The planner then plans it on that robot.
//!
//! The reach is an envelope (a capsule around the path the robot's base can
//! take), not a plan: a task inside it may still find no collision-free
//! motion, and the robot says so; a task outside it is refused at once,
//! naming a robot that reaches it.

use serde::{Deserialize, Serialize};

use crate::state::Carrier;

/// Where a robot's tool can get: within `radius` of the segment from `from`
/// to `to` (the path its base can take: one point for a fixed robot, the
/// track's ends for one on a track). Site frame, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Reach {
    pub from: [f64; 3],
    pub to: [f64; 3],
    pub radius: f64,
}

impl Reach {
    /// How far `p` is from the base's path.
    pub fn distance(&self, p: [f64; 3]) -> f64 {
        let d: [f64; 3] = std::array::from_fn(|i| self.to[i] - self.from[i]);
        let w: [f64; 3] = std::array::from_fn(|i| p[i] - self.from[i]);
        let len2: f64 = d.iter().map(|v| v * v).sum();
        let s = if len2 > 0.0 { (dot(&w, &d) / len2).clamp(0.0, 1.0) } else { 0.0 };
        (0..3).map(|i| (w[i] - s * d[i]).powi(2)).sum::<f64>().sqrt()
    }

    /// Whether `p` is within the envelope.
    pub fn reaches(&self, p: [f64; 3]) -> bool {
        self.distance(p) <= self.radius
    }
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// One robot on the site, as the guard knows it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SiteRobot {
    /// Its name on the site, as the worker says it and the chat shows it
    /// ("robot2").
    pub name: String,
    /// Where its tool gets; `None`: everywhere (not checked).
    pub reach: Option<Reach>,
    /// What it may carry; `None`: not checked.
    pub carrier: Option<Carrier>,
}

impl SiteRobot {
    /// A robot with nothing checked but its name.
    pub fn named(name: impl Into<String>) -> Self {
        SiteRobot {
            name: name.into(),
            reach: None,
            carrier: None,
        }
    }

    /// Whether its envelope takes in every point.
    pub fn reaches_all(&self, points: &[[f64; 3]]) -> bool {
        self.reach.as_ref().is_none_or(|r| points.iter().all(|p| r.reaches(*p)))
    }

    /// How far the points are from its base's path, summed (0 where its reach
    /// is not known).
    pub fn distance_to(&self, points: &[[f64; 3]]) -> f64 {
        self.reach.as_ref().map_or(0.0, |r| points.iter().map(|p| r.distance(*p)).sum())
    }
}
