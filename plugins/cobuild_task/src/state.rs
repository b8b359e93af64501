//! The task state (what is installed where) and the guard that checks every
//! proposed task against it.
//!
//! [`TaskState::propose`] is deterministic and answers in microseconds on sites of
//! tens of thousands of elements: everything it needs is indexed (ID → slot, and per
//! size class the free targets and free destinations in left-to-right order), so no
//! call scans the site.

use std::collections::{BTreeSet, HashMap};
use std::fmt;

use serde::{Deserialize, Serialize};

use crate::robots::SiteRobot;
use crate::site::{ElementId, Pose, Role, Site};

/// How many alternatives a rejection carries at most (left to right).
pub const DEFAULT_ALTERNATIVES: usize = 4;

/// What the worker asked for: every target and destination the instruction (words
/// and pointing together) mentioned. More than one distinct ID on a side is a
/// conflict; none is missing information.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TaskRequest {
    pub targets: Vec<ElementId>,
    pub destinations: Vec<ElementId>,
    /// The robot the worker named for it ("robot two, …"); `None`: the guard
    /// chooses among the site's robots.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<String>,
}

impl TaskRequest {
    /// One target and one destination.
    pub fn new(target: impl Into<ElementId>, destination: impl Into<ElementId>) -> Self {
        TaskRequest {
            targets: vec![target.into()],
            destinations: vec![destination.into()],
            robot: None,
        }
    }

    /// The same request, for the robot the worker named.
    pub fn by(mut self, robot: Option<String>) -> Self {
        self.robot = robot;
        self
    }

    fn distinct(ids: &[ElementId]) -> Vec<ElementId> {
        let mut out: Vec<ElementId> = Vec::with_capacity(ids.len());
        for id in ids {
            if !out.contains(id) {
                out.push(id.clone());
            }
        }
        out
    }
}

/// A task the guard accepts: both IDs exist, fit, and are free.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Proposal {
    pub target: ElementId,
    pub destination: ElementId,
    /// Where the target is now.
    pub pick: Pose,
    /// Where it goes.
    pub place: Pose,
    /// The robot that will do it, on a site whose robots the guard knows
    /// ([`TaskState::with_robots`]).
    pub robot: Option<String>,
}

/// A task: a target for a destination.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Task {
    pub target: ElementId,
    pub destination: ElementId,
}

impl Task {
    pub fn new(target: impl Into<ElementId>, destination: impl Into<ElementId>) -> Self {
        Task {
            target: target.into(),
            destination: destination.into(),
        }
    }
}

impl From<&Task> for TaskRequest {
    /// The request for exactly this task.
    fn from(t: &Task) -> Self {
        TaskRequest::new(t.target.clone(), t.destination.clone())
    }
}

impl From<&Proposal> for Task {
    fn from(p: &Proposal) -> Self {
        Task {
            target: p.target.clone(),
            destination: p.destination.clone(),
        }
    }
}

impl fmt::Display for Task {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // In any trade's words: Trade::task_words names the roles.
        write!(f, "{} → {}", self.target, self.destination)
    }
}

/// What is already installed.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Installed {
    /// The panel is already on the wall, at `at`.
    Target { target: ElementId, at: ElementId },
    /// The destination already holds panel `by`.
    Destination {
        destination: ElementId,
        by: ElementId,
    },
}

/// One side of a conflict: several IDs where one was wanted.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Conflict {
    pub role: Role,
    pub ids: Vec<ElementId>,
}

/// Why the guard refuses a task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Reason {
    /// The panel's size doesn't go on that destination (or it takes no panel).
    MismatchedPairing {
        target: ElementId,
        size: String,
        destination: ElementId,
        accepts: Vec<String>,
    },
    /// No such element on the site (or it is of the other role).
    NotPresent {
        role: Role,
        id: ElementId,
        is_other_role: bool,
    },
    AlreadyInstalled {
        what: Installed,
    },
    /// Something is missing, or two things were said where one was wanted.
    PartialInformation {
        missing: Vec<Role>,
        conflicting: Vec<Conflict>,
    },
    /// The panel weighs more than the robot may carry.
    BeyondPayload {
        target: ElementId,
        /// The panel's mass, kg.
        mass_kg: f64,
        /// The robot, as the worker knows it.
        robot: String,
        payload_kg: f64,
        /// Robots that would carry it, with their payloads, lightest first.
        would_do: Vec<(String, f64)>,
    },
    /// The worker named a robot the site does not have.
    NoSuchRobot {
        name: String,
        /// The site's robots.
        known: Vec<String>,
    },
    /// "Undo" of an installed panel: the robot does not take panels down
    /// (that is the crew's work, and a BIM issue).
    CantUndo {
        target: ElementId,
        at: ElementId,
    },
    /// The robot named (or, none named, every robot on the site) can't reach
    /// the panel where it is or the destination.
    OutOfReach {
        target: ElementId,
        destination: ElementId,
        /// The robots that were asked.
        robots: Vec<String>,
        /// Other robots of the site that reach both.
        would_do: Vec<String>,
    },
}

/// The robot that carries the panels, as the guard needs it: its payload,
/// and which other robots would carry what it can't.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Carrier {
    /// Its name in words ("the UR10e").
    pub robot: String,
    /// The most it may carry, kg (what its maker rates it for, less the
    /// gripper's mass where that is known).
    pub payload_kg: f64,
    /// Other robots and their payloads, to name one that would do.
    pub others: Vec<(String, f64)>,
}

/// The four kinds of wrong instruction, as the evaluation names them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RejectionKind {
    MismatchedPairing,
    NotPresent,
    AlreadyInstalled,
    PartialInformation,
    /// Not one of the paper's four: the instruction is right, the robot
    /// can't carry the panel.
    BeyondPayload,
    /// Not one of the paper's four: the worker named a robot the site lacks.
    NoSuchRobot,
    /// Not one of the paper's four: no robot asked reaches both ends.
    OutOfReach,
    /// Not one of the paper's four: "undo" of an installed panel.
    CantUndo,
}

impl RejectionKind {
    pub const ALL: [RejectionKind; 8] = [
        RejectionKind::MismatchedPairing,
        RejectionKind::NotPresent,
        RejectionKind::AlreadyInstalled,
        RejectionKind::PartialInformation,
        RejectionKind::BeyondPayload,
        RejectionKind::NoSuchRobot,
        RejectionKind::OutOfReach,
        RejectionKind::CantUndo,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            RejectionKind::MismatchedPairing => "mismatched_pairing",
            RejectionKind::NotPresent => "not_present",
            RejectionKind::AlreadyInstalled => "already_installed",
            RejectionKind::PartialInformation => "partial_information",
            RejectionKind::BeyondPayload => "beyond_payload",
            RejectionKind::NoSuchRobot => "no_such_robot",
            RejectionKind::OutOfReach => "out_of_reach",
            RejectionKind::CantUndo => "cant_undo",
        }
    }

    pub fn parse(s: &str) -> Option<RejectionKind> {
        RejectionKind::ALL.into_iter().find(|k| k.as_str() == s)
    }
}

/// Valid choices near what was asked: free destinations that take the panel, free
/// panels that fit the destination, each left to right and capped.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Alternatives {
    pub destinations: Vec<ElementId>,
    pub targets: Vec<ElementId>,
}

impl Alternatives {
    pub fn is_empty(&self) -> bool {
        self.destinations.is_empty() && self.targets.is_empty()
    }
}

/// A refused task: the typed reason and what would work instead.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rejection {
    pub reason: Reason,
    pub alternatives: Alternatives,
}

impl Rejection {
    pub fn kind(&self) -> RejectionKind {
        match self.reason {
            Reason::MismatchedPairing { .. } => RejectionKind::MismatchedPairing,
            Reason::NotPresent { .. } => RejectionKind::NotPresent,
            Reason::AlreadyInstalled { .. } => RejectionKind::AlreadyInstalled,
            Reason::PartialInformation { .. } => RejectionKind::PartialInformation,
            Reason::BeyondPayload { .. } => RejectionKind::BeyondPayload,
            Reason::NoSuchRobot { .. } => RejectionKind::NoSuchRobot,
            Reason::OutOfReach { .. } => RejectionKind::OutOfReach,
            Reason::CantUndo { .. } => RejectionKind::CantUndo,
        }
    }
}

impl fmt::Display for Reason {
    /// In English ([`ReasonWords`](crate::ReasonWords)' defaults).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&crate::ReasonWords::default().tell(self))
    }
}

impl Rejection {
    /// The reason and the alternatives in these words (English in a trade's
    /// nouns: `ReasonWords::on(site.trade())`).
    pub fn told(&self, words: &crate::ReasonWords) -> String {
        let mut out = words.tell(&self.reason);
        let a = &self.alternatives;
        if !a.destinations.is_empty() {
            out.push_str(&format!(
                " Free {} that take it: {}.",
                words.destination_plural,
                words.ids(Role::Destination, &a.destinations)
            ));
        }
        if !a.targets.is_empty() {
            out.push_str(&format!(" Free {} that fit: {}.", words.target_plural, words.ids(Role::Target, &a.targets)));
        }
        out
    }
}

/// In English, naming no trade ("target 501", "destination 602"): see
/// [`Rejection::told`] for a trade's nouns.
impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.told(&crate::ReasonWords::default()))
    }
}

impl std::error::Error for Rejection {}

/// What is installed where, on one site, with the indexes the guard needs.
#[derive(Clone, Debug)]
pub struct TaskState {
    site: Site,
    /// By target slot: the destination slot it is installed at.
    installed_at: Vec<Option<usize>>,
    /// By destination slot: the target slot it holds.
    occupant: Vec<Option<usize>>,
    /// Per size class: free destinations that accept it, by left-to-right order.
    free_destinations: HashMap<String, BTreeSet<usize>>,
    /// Per size class: free target slots.
    free_targets: HashMap<String, BTreeSet<usize>>,
    installed_count: usize,
    max_alternatives: usize,
    /// The robot, where the guard checks what it can carry.
    carrier: Option<Carrier>,
    /// The site's robots, where the guard gives each task to one.
    robots: Vec<SiteRobot>,
}

impl TaskState {
    /// A site with nothing installed.
    pub fn new(site: Site) -> Self {
        let mut free_destinations: HashMap<String, BTreeSet<usize>> = HashMap::new();
        for (i, d) in site.destinations().iter().enumerate() {
            for size in &d.accepts {
                free_destinations.entry(size.clone()).or_default().insert(i);
            }
        }
        let mut free_targets: HashMap<String, BTreeSet<usize>> = HashMap::new();
        for (i, t) in site.targets().iter().enumerate() {
            free_targets.entry(t.size.clone()).or_default().insert(i);
        }
        TaskState {
            installed_at: vec![None; site.targets().len()],
            occupant: vec![None; site.destinations().len()],
            site,
            free_destinations,
            free_targets,
            installed_count: 0,
            max_alternatives: DEFAULT_ALTERNATIVES,
            carrier: None,
            robots: Vec::new(),
        }
    }

    /// The guard also checks each panel's mass against this robot's payload.
    pub fn with_carrier(mut self, carrier: Option<Carrier>) -> Self {
        self.carrier = carrier;
        self
    }

    /// The site's robots: the guard gives each task it accepts to one of
    /// them (their carriers take the place of [`TaskState::with_carrier`]'s).
    pub fn with_robots(mut self, robots: Vec<SiteRobot>) -> Self {
        self.robots = robots;
        self
    }

    /// The site's robots, as [`TaskState::with_robots`] gave them.
    pub fn robots(&self) -> &[SiteRobot] {
        &self.robots
    }

    /// The robot whose payload the guard checks, where one is set.
    pub fn carrier(&self) -> Option<&Carrier> {
        self.carrier.as_ref()
    }

    /// How many alternatives a rejection lists at most.
    pub fn with_max_alternatives(mut self, n: usize) -> Self {
        self.max_alternatives = n;
        self
    }

    pub fn site(&self) -> &Site {
        &self.site
    }

    /// Installed tasks, in target order.
    pub fn installed(&self) -> impl Iterator<Item = Task> + '_ {
        self.installed_at.iter().enumerate().filter_map(|(t, d)| {
            d.map(|d| Task {
                target: self.site.targets()[t].id.clone(),
                destination: self.site.destinations()[d].id.clone(),
            })
        })
    }

    pub fn installed_count(&self) -> usize {
        self.installed_count
    }

    /// Where a target is installed, if it is.
    pub fn installed_at(&self, target: &str) -> Option<&ElementId> {
        let t = self.site.target_index(target)?;
        self.installed_at[t].map(|d| &self.site.destinations()[d].id)
    }

    /// Which target a destination holds, if any.
    pub fn occupant(&self, destination: &str) -> Option<&ElementId> {
        let d = self.site.destination_index(destination)?;
        self.occupant[d].map(|t| &self.site.targets()[t].id)
    }

    /// Free destinations that take this size, left to right.
    pub fn free_destinations_for(&self, size: &str) -> impl Iterator<Item = &ElementId> {
        self.free_destinations
            .get(size)
            .into_iter()
            .flatten()
            .map(|&d| &self.site.destinations()[d].id)
    }

    /// Free targets of this size, in site order.
    pub fn free_targets_of(&self, size: &str) -> impl Iterator<Item = &ElementId> {
        self.free_targets
            .get(size)
            .into_iter()
            .flatten()
            .map(|&t| &self.site.targets()[t].id)
    }

    fn alternatives_for_target(&self, t: usize) -> Vec<ElementId> {
        if self.installed_at[t].is_some() {
            return Vec::new();
        }
        self.free_destinations_for(&self.site.targets()[t].size)
            .take(self.max_alternatives)
            .cloned()
            .collect()
    }

    fn alternatives_for_destination(&self, d: usize) -> Vec<ElementId> {
        self.free_targets_for(d, |_| true)
    }

    /// Free targets that fit destination `d` (while it is free) and pass
    /// `keep`, capped.
    fn free_targets_for(&self, d: usize, keep: impl Fn(&crate::site::Target) -> bool) -> Vec<ElementId> {
        if self.occupant[d].is_some() {
            return Vec::new();
        }
        let mut out = Vec::new();
        for size in &self.site.destinations()[d].accepts {
            for id in self.free_targets_of(size) {
                if out.len() >= self.max_alternatives {
                    return out;
                }
                if self.site.target(id.as_str()).is_some_and(&keep) {
                    out.push(id.clone());
                }
            }
        }
        out
    }

    /// Any free pairs at all, for "what else can I do?" answers: free panels first
    /// with their first free destination.
    pub fn any_free_task(&self) -> Option<Task> {
        for size in self.site.sizes() {
            if let (Some(t), Some(d)) = (
                self.free_targets_of(size).next(),
                self.free_destinations_for(size).next(),
            ) {
                return Some(Task {
                    target: t.clone(),
                    destination: d.clone(),
                });
            }
        }
        None
    }

    /// The robot the guard gives `task` to ([`TaskState::propose`]), with
    /// `named` the robot the worker named for it; `None` where it refuses
    /// the task or the site's robots are not known.
    pub fn robot_for(&self, task: &Task, named: Option<String>) -> Option<String> {
        self.propose(&TaskRequest::from(task).by(named)).ok().and_then(|p| p.robot)
    }

    /// The guard: checks a request against the site and what is installed.
    ///
    /// Order of checks: every mentioned ID must exist in its role; then exactly one
    /// target and one destination; then the panel must be free; then it must fit
    /// the destination; then the destination must be free; then, where a
    /// [`Carrier`] is set, the robot must be able to carry the panel (the
    /// alternatives are then the free panels light enough that fit).
    ///
    /// Where the site's robots are known ([`TaskState::with_robots`]), the
    /// task goes to one of them ([`Proposal::robot`]): the one the request
    /// names (refused if the site has none of that name), else, of those
    /// whose [`Reach`](crate::Reach) takes in the panel and its destination
    /// and that carry the panel, the nearest. With several robots, one named
    /// that doesn't reach is refused, naming those that do; with one, reach
    /// is left to its planner. A panel none of them can carry is refused
    /// with the first reaching robot's payload.
    pub fn propose(&self, request: &TaskRequest) -> Result<Proposal, Rejection> {
        let mut p = self.propose_on_site(request)?;
        if self.robots.is_empty() {
            if let Some(c) = &self.carrier {
                self.check_payload(c, &p)?;
            }
            return Ok(p);
        }
        let refuse = |reason| Rejection { reason, alternatives: Alternatives::default() };
        let asked: Vec<&SiteRobot> = match &request.robot {
            Some(name) => match self.robot(name) {
                Some(r) => vec![r],
                None => {
                    let known = self.robots.iter().map(|r| r.name.clone()).collect();
                    return Err(refuse(Reason::NoSuchRobot { name: name.clone(), known }));
                }
            },
            None => self.robots.iter().collect(),
        };
        // With one robot, its planner tells what it can't reach, and the
        // nearest free destination it would. The ends are where the tool
        // holds the panel: the middle of its front face.
        let grip = match self.site.target(p.target.as_str()) {
            Some(t) => [0.0, -t.dimensions[2], t.dimensions[1] / 2.0],
            None => [0.0; 3],
        };
        let ends = [p.pick.apply(grip), p.place.apply(grip)];
        let several = self.robots.len() > 1;
        let reaching: Vec<&SiteRobot> = asked.iter().copied().filter(|r| !several || r.reaches_all(&ends)).collect();
        if reaching.is_empty() {
            let would_do = self
                .robots
                .iter()
                .filter(|r| !asked.iter().any(|a| a.name == r.name) && r.reaches_all(&ends))
                .map(|r| r.name.clone())
                .collect();
            return Err(refuse(Reason::OutOfReach {
                target: p.target,
                destination: p.destination,
                robots: asked.iter().map(|r| r.name.clone()).collect(),
                would_do,
            }));
        }
        let mass = self.site.target(p.target.as_str()).map_or(0.0, |t| self.site.mass_of(t));
        let chosen = reaching
            .iter()
            .filter(|r| r.carrier.as_ref().is_none_or(|c| mass <= c.payload_kg))
            .min_by(|a, b| a.distance_to(&ends).total_cmp(&b.distance_to(&ends)));
        match chosen {
            Some(r) => p.robot = Some(r.name.clone()),
            None => {
                if let Some(c) = &reaching[0].carrier {
                    self.check_payload(c, &p)?;
                }
            }
        }
        Ok(p)
    }

    /// The site's robot called `name` (any case).
    pub fn robot(&self, name: &str) -> Option<&SiteRobot> {
        self.robots.iter().find(|r| r.name.eq_ignore_ascii_case(name))
    }

    /// Refuses a panel heavier than `c` may carry.
    fn check_payload(&self, c: &Carrier, p: &Proposal) -> Result<(), Rejection> {
        let (Some(t), Some(d)) =
            (self.site.target_index(p.target.as_str()), self.site.destination_index(p.destination.as_str()))
        else {
            return Ok(());
        };
        let mass = self.site.mass_of(&self.site.targets()[t]);
        if mass <= c.payload_kg {
            return Ok(());
        }
        let mut would_do: Vec<(String, f64)> = c.others.iter().filter(|(_, kg)| *kg >= mass).cloned().collect();
        would_do.sort_by(|a, b| a.1.total_cmp(&b.1));
        would_do.truncate(3);
        let lighter = self.free_targets_for(d, |o| self.site.mass_of(o) <= c.payload_kg);
        Err(Rejection {
            reason: Reason::BeyondPayload {
                target: p.target.clone(),
                mass_kg: mass,
                robot: c.robot.clone(),
                payload_kg: c.payload_kg,
                would_do,
            },
            alternatives: Alternatives {
                destinations: Vec::new(),
                targets: lighter,
            },
        })
    }

    /// The guard's checks of the site and what is installed, without the
    /// robot's payload (a panel installed is installed, whoever carried it).
    fn propose_on_site(&self, request: &TaskRequest) -> Result<Proposal, Rejection> {
        let targets = TaskRequest::distinct(&request.targets);
        let destinations = TaskRequest::distinct(&request.destinations);
        let reject = |reason, alternatives| {
            Err(Rejection {
                reason,
                alternatives,
            })
        };

        for (role, ids) in [(Role::Target, &targets), (Role::Destination, &destinations)] {
            for id in ids {
                let known = match role {
                    Role::Target => self.site.target_index(id.as_str()).is_some(),
                    Role::Destination => self.site.destination_index(id.as_str()).is_some(),
                    Role::Robot => false,
                };
                if !known {
                    let is_other_role = self.site.role_of(id.as_str()).is_some();
                    // Offer what fits the other side where that side is clear.
                    let mut alternatives = Alternatives::default();
                    match role {
                        Role::Target => {
                            if let [d] = destinations.as_slice()
                                && let Some(d) = self.site.destination_index(d.as_str())
                            {
                                alternatives.targets = self.alternatives_for_destination(d);
                            }
                        }
                        Role::Destination => {
                            if let [t] = targets.as_slice()
                                && let Some(t) = self.site.target_index(t.as_str())
                            {
                                alternatives.destinations = self.alternatives_for_target(t);
                            }
                        }
                        Role::Robot => {}
                    }
                    return reject(
                        Reason::NotPresent {
                            role,
                            id: id.clone(),
                            is_other_role,
                        },
                        alternatives,
                    );
                }
            }
        }

        if targets.len() != 1 || destinations.len() != 1 {
            let mut missing = Vec::new();
            let mut conflicting = Vec::new();
            let mut alternatives = Alternatives::default();
            match targets.len() {
                0 => missing.push(Role::Target),
                1 => {}
                _ => conflicting.push(Conflict {
                    role: Role::Target,
                    ids: targets.clone(),
                }),
            }
            match destinations.len() {
                0 => missing.push(Role::Destination),
                1 => {}
                _ => conflicting.push(Conflict {
                    role: Role::Destination,
                    ids: destinations.clone(),
                }),
            }
            if let [t] = targets.as_slice() {
                alternatives.destinations =
                    self.alternatives_for_target(self.site.target_index(t.as_str()).unwrap_or(0));
            }
            if let [d] = destinations.as_slice() {
                alternatives.targets = self.alternatives_for_destination(
                    self.site.destination_index(d.as_str()).unwrap_or(0),
                );
            }
            return reject(
                Reason::PartialInformation {
                    missing,
                    conflicting,
                },
                alternatives,
            );
        }

        let (t_id, d_id) = (&targets[0], &destinations[0]);
        let t = self
            .site
            .target_index(t_id.as_str())
            .expect("checked above");
        let d = self
            .site
            .destination_index(d_id.as_str())
            .expect("checked above");
        let target = &self.site.targets()[t];
        let destination = &self.site.destinations()[d];

        if let Some(at) = self.installed_at[t] {
            let alternatives = Alternatives {
                destinations: Vec::new(),
                targets: self.alternatives_for_destination(d),
            };
            return reject(
                Reason::AlreadyInstalled {
                    what: Installed::Target {
                        target: t_id.clone(),
                        at: self.site.destinations()[at].id.clone(),
                    },
                },
                alternatives,
            );
        }
        if !destination.accepts_size(&target.size) {
            let alternatives = Alternatives {
                destinations: self.alternatives_for_target(t),
                targets: self.alternatives_for_destination(d),
            };
            return reject(
                Reason::MismatchedPairing {
                    target: t_id.clone(),
                    size: target.size.clone(),
                    destination: d_id.clone(),
                    accepts: destination.accepts.clone(),
                },
                alternatives,
            );
        }
        if let Some(by) = self.occupant[d] {
            let alternatives = Alternatives {
                destinations: self.alternatives_for_target(t),
                targets: Vec::new(),
            };
            return reject(
                Reason::AlreadyInstalled {
                    what: Installed::Destination {
                        destination: d_id.clone(),
                        by: self.site.targets()[by].id.clone(),
                    },
                },
                alternatives,
            );
        }
        Ok(Proposal {
            target: t_id.clone(),
            destination: d_id.clone(),
            pick: target.pose,
            place: self.site.placement(target, destination),
            robot: None,
        })
    }

    /// Records a completed installation, after checking it with the guard once
    /// more: a panel is never installed twice.
    pub fn install(&mut self, task: &Task) -> Result<Proposal, Rejection> {
        let proposal = self.propose_on_site(&TaskRequest::from(task))?;
        let t = self
            .site
            .target_index(task.target.as_str())
            .expect("proposed");
        let d = self
            .site
            .destination_index(task.destination.as_str())
            .expect("proposed");
        self.installed_at[t] = Some(d);
        self.occupant[d] = Some(t);
        self.installed_count += 1;
        let site = self.site.clone();
        if let Some(set) = self.free_targets.get_mut(&site.targets()[t].size) {
            set.remove(&t);
        }
        for size in &site.destinations()[d].accepts {
            if let Some(set) = self.free_destinations.get_mut(size) {
                set.remove(&d);
            }
        }
        Ok(proposal)
    }
}
