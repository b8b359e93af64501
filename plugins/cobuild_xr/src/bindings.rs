//! Cobuild's controller actions and their suggested bindings for the common
//! OpenXR interaction profiles, as data: what the OpenXR layer hands to
//! `xrSuggestInteractionProfileBindings`, and what the tests check against the
//! spec's list of each profile's input and output paths.

/// What a binding delivers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ActionType {
    Pose,
    /// A button (`…/click`, `…/touch`); a boolean action also binds to a
    /// float component, which the runtime thresholds.
    Boolean,
    /// An analogue component (`…/value`, `…/force`).
    Float,
    Vector2,
    Haptic,
}

/// Cobuild's actions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Action {
    /// Where a hand points: the pointer ray.
    Aim,
    /// Select what the ray points at (and click the chat panel).
    Select,
    /// Push-to-talk.
    Talk,
    /// Approve, when the dialogue allows it.
    Approve,
    /// The grip, each hand's: the left takes the chat panel and places it;
    /// both held together stop the robots.
    Grip,
    /// Snap turn (x) and teleport (y, forward).
    Locomotion,
    /// A pulse on hover-enter and select.
    Haptic,
}

impl Action {
    pub const ALL: [Action; 7] = [
        Action::Aim,
        Action::Select,
        Action::Talk,
        Action::Approve,
        Action::Grip,
        Action::Locomotion,
        Action::Haptic,
    ];

    /// The action's OpenXR name (lower case, digits, `-_.`).
    pub fn name(self) -> &'static str {
        match self {
            Action::Aim => "aim",
            Action::Select => "select",
            Action::Talk => "talk",
            Action::Approve => "approve",
            Action::Grip => "grip",
            Action::Locomotion => "locomotion",
            Action::Haptic => "haptic",
        }
    }

    pub fn localized_name(self) -> &'static str {
        match self {
            Action::Aim => "Point",
            Action::Select => "Select",
            Action::Talk => "Push to talk",
            Action::Approve => "Approve",
            Action::Grip => "Grip (left: move the chat panel; both: stop)",
            Action::Locomotion => "Turn and teleport",
            Action::Haptic => "Pulse",
        }
    }

    pub fn action_type(self) -> ActionType {
        match self {
            Action::Aim => ActionType::Pose,
            Action::Select | Action::Talk | Action::Approve | Action::Grip => {
                ActionType::Boolean
            }
            Action::Locomotion => ActionType::Vector2,
            Action::Haptic => ActionType::Haptic,
        }
    }
}

pub const KHR_SIMPLE: &str = "/interaction_profiles/khr/simple_controller";
pub const OCULUS_TOUCH: &str = "/interaction_profiles/oculus/touch_controller";
pub const VALVE_INDEX: &str = "/interaction_profiles/valve/index_controller";
pub const HTC_VIVE: &str = "/interaction_profiles/htc/vive_controller";
pub const HAND_INTERACTION: &str = "/interaction_profiles/ext/hand_interaction_ext";

/// The interaction profiles Cobuild suggests bindings for, most specific first.
pub const PROFILES: [&str; 5] = [
    OCULUS_TOUCH,
    VALVE_INDEX,
    HTC_VIVE,
    HAND_INTERACTION,
    KHR_SIMPLE,
];

/// The OpenXR extension a profile needs, if any.
pub fn required_extension(profile: &str) -> Option<&'static str> {
    (profile == HAND_INTERACTION).then_some("XR_EXT_hand_interaction")
}

/// Which face button is push-to-talk (the other of the pair approves); in a
/// configuration file `"a"` or `"b"`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum TalkButton {
    /// A (Touch, Index) / trackpad click (Vive) / menu (simple).
    #[default]
    #[cfg_attr(feature = "serde", serde(rename = "a"))]
    Lower,
    /// B (Touch, Index) / menu (Vive) / menu (simple, left hand).
    #[cfg_attr(feature = "serde", serde(rename = "b"))]
    Upper,
}

/// One suggested binding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Binding {
    pub action: Action,
    /// A full path: `/user/hand/right/input/trigger/value`.
    pub path: &'static str,
}

const fn b(action: Action, path: &'static str) -> Binding {
    Binding { action, path }
}

/// Suggested bindings for `profile` (empty for one Cobuild doesn't know).
pub fn suggested(profile: &str, talk: TalkButton) -> Vec<Binding> {
    use Action::*;
    let swap = |v: &mut Vec<Binding>| {
        if talk == TalkButton::Upper {
            for x in v.iter_mut() {
                x.action = match x.action {
                    Talk => Approve,
                    Approve => Talk,
                    a => a,
                };
            }
        }
    };
    let mut v = match profile {
        OCULUS_TOUCH => vec![
            b(Aim, "/user/hand/right/input/aim/pose"),
            b(Aim, "/user/hand/left/input/aim/pose"),
            b(Select, "/user/hand/right/input/trigger/value"),
            b(Select, "/user/hand/left/input/trigger/value"),
            b(Talk, "/user/hand/right/input/a/click"),
            b(Approve, "/user/hand/right/input/b/click"),
            b(Grip, "/user/hand/left/input/squeeze/value"),
            b(Grip, "/user/hand/right/input/squeeze/value"),
            b(Locomotion, "/user/hand/right/input/thumbstick"),
            b(Haptic, "/user/hand/right/output/haptic"),
            b(Haptic, "/user/hand/left/output/haptic"),
        ],
        VALVE_INDEX => vec![
            b(Aim, "/user/hand/right/input/aim/pose"),
            b(Aim, "/user/hand/left/input/aim/pose"),
            b(Select, "/user/hand/right/input/trigger/click"),
            b(Select, "/user/hand/left/input/trigger/click"),
            b(Talk, "/user/hand/right/input/a/click"),
            b(Approve, "/user/hand/right/input/b/click"),
            b(Grip, "/user/hand/left/input/squeeze/value"),
            b(Grip, "/user/hand/right/input/squeeze/value"),
            b(Locomotion, "/user/hand/right/input/thumbstick"),
            b(Haptic, "/user/hand/right/output/haptic"),
            b(Haptic, "/user/hand/left/output/haptic"),
        ],
        HTC_VIVE => vec![
            b(Aim, "/user/hand/right/input/aim/pose"),
            b(Aim, "/user/hand/left/input/aim/pose"),
            b(Select, "/user/hand/right/input/trigger/click"),
            b(Select, "/user/hand/left/input/trigger/click"),
            b(Talk, "/user/hand/right/input/trackpad/click"),
            b(Approve, "/user/hand/right/input/menu/click"),
            b(Grip, "/user/hand/left/input/squeeze/click"),
            b(Grip, "/user/hand/right/input/squeeze/click"),
            b(Locomotion, "/user/hand/right/input/trackpad"),
            b(Haptic, "/user/hand/right/output/haptic"),
            b(Haptic, "/user/hand/left/output/haptic"),
        ],
        HAND_INTERACTION => vec![
            b(Aim, "/user/hand/right/input/aim/pose"),
            b(Aim, "/user/hand/left/input/aim/pose"),
            b(Select, "/user/hand/right/input/pinch_ext/value"),
            b(Talk, "/user/hand/left/input/pinch_ext/value"),
            b(Grip, "/user/hand/left/input/grasp_ext/value"),
            b(Grip, "/user/hand/right/input/grasp_ext/value"),
        ],
        KHR_SIMPLE => vec![
            b(Aim, "/user/hand/right/input/aim/pose"),
            b(Aim, "/user/hand/left/input/aim/pose"),
            b(Select, "/user/hand/right/input/select/click"),
            b(Select, "/user/hand/left/input/select/click"),
            b(Talk, "/user/hand/right/input/menu/click"),
            b(Approve, "/user/hand/left/input/menu/click"),
            b(Haptic, "/user/hand/right/output/haptic"),
            b(Haptic, "/user/hand/left/output/haptic"),
        ],
        _ => vec![],
    };
    swap(&mut v);
    v
}

/// The input and output components a profile has, per the OpenXR 1.1 spec
/// (§6.4 "Interaction Profiles" and XR_EXT_hand_interaction), with the type
/// each delivers; `hands` says which of `left` / `right` have it.
pub fn components(profile: &str) -> Vec<(&'static str, ActionType, &'static [&'static str])> {
    use ActionType::*;
    const BOTH: &[&str] = &["left", "right"];
    const LEFT: &[&str] = &["left"];
    const RIGHT: &[&str] = &["right"];
    let poses = [
        ("input/grip/pose", Pose, BOTH),
        ("input/aim/pose", Pose, BOTH),
    ];
    let mut v: Vec<(&'static str, ActionType, &'static [&'static str])> = poses.to_vec();
    match profile {
        KHR_SIMPLE => v.extend([
            ("input/select/click", Boolean, BOTH),
            ("input/menu/click", Boolean, BOTH),
            ("output/haptic", Haptic, BOTH),
        ]),
        OCULUS_TOUCH => v.extend([
            ("input/x/click", Boolean, LEFT),
            ("input/x/touch", Boolean, LEFT),
            ("input/y/click", Boolean, LEFT),
            ("input/y/touch", Boolean, LEFT),
            ("input/menu/click", Boolean, LEFT),
            ("input/a/click", Boolean, RIGHT),
            ("input/a/touch", Boolean, RIGHT),
            ("input/b/click", Boolean, RIGHT),
            ("input/b/touch", Boolean, RIGHT),
            ("input/system/click", Boolean, RIGHT),
            ("input/squeeze/value", Boolean, BOTH),
            ("input/trigger/value", Boolean, BOTH),
            ("input/trigger/touch", Boolean, BOTH),
            ("input/thumbstick", Vector2, BOTH),
            ("input/thumbstick/click", Boolean, BOTH),
            ("input/thumbstick/touch", Boolean, BOTH),
            ("input/thumbrest/touch", Boolean, BOTH),
            ("output/haptic", Haptic, BOTH),
        ]),
        VALVE_INDEX => v.extend([
            ("input/system/click", Boolean, BOTH),
            ("input/system/touch", Boolean, BOTH),
            ("input/a/click", Boolean, BOTH),
            ("input/a/touch", Boolean, BOTH),
            ("input/b/click", Boolean, BOTH),
            ("input/b/touch", Boolean, BOTH),
            ("input/squeeze/value", Boolean, BOTH),
            ("input/squeeze/force", Boolean, BOTH),
            ("input/trigger/click", Boolean, BOTH),
            ("input/trigger/value", Boolean, BOTH),
            ("input/trigger/touch", Boolean, BOTH),
            ("input/thumbstick", Vector2, BOTH),
            ("input/thumbstick/click", Boolean, BOTH),
            ("input/thumbstick/touch", Boolean, BOTH),
            ("input/trackpad", Vector2, BOTH),
            ("input/trackpad/force", Boolean, BOTH),
            ("input/trackpad/touch", Boolean, BOTH),
            ("output/haptic", Haptic, BOTH),
        ]),
        HTC_VIVE => v.extend([
            ("input/system/click", Boolean, BOTH),
            ("input/squeeze/click", Boolean, BOTH),
            ("input/menu/click", Boolean, BOTH),
            ("input/trigger/click", Boolean, BOTH),
            ("input/trigger/value", Boolean, BOTH),
            ("input/trackpad", Vector2, BOTH),
            ("input/trackpad/click", Boolean, BOTH),
            ("input/trackpad/touch", Boolean, BOTH),
            ("output/haptic", Haptic, BOTH),
        ]),
        HAND_INTERACTION => v.extend([
            ("input/pinch_ext/pose", Pose, BOTH),
            ("input/poke_ext/pose", Pose, BOTH),
            ("input/pinch_ext/value", Boolean, BOTH),
            ("input/pinch_ext/ready_ext", Boolean, BOTH),
            ("input/aim_activate_ext/value", Boolean, BOTH),
            ("input/aim_activate_ext/ready_ext", Boolean, BOTH),
            ("input/grasp_ext/value", Boolean, BOTH),
            ("input/grasp_ext/ready_ext", Boolean, BOTH),
        ]),
        _ => v.clear(),
    }
    for c in &mut v {
        if c.0.ends_with("/value") || c.0.ends_with("/force") {
            c.1 = Float;
        }
    }
    v
}

/// Why a binding is not valid for its profile, if it isn't.
pub fn check(profile: &str, binding: &Binding) -> Result<(), String> {
    let path = binding.path;
    let rest = path
        .strip_prefix("/user/hand/")
        .ok_or_else(|| format!("{path}: not under /user/hand/"))?;
    let (hand, component) = rest
        .split_once('/')
        .ok_or_else(|| format!("{path}: no component"))?;
    if hand != "left" && hand != "right" {
        return Err(format!("{path}: no hand {hand:?}"));
    }
    let found = components(profile)
        .into_iter()
        .find(|(c, ..)| *c == component)
        .ok_or_else(|| format!("{path}: {profile} has no {component}"))?;
    if !found.2.contains(&hand) {
        return Err(format!(
            "{path}: {profile} has {component} only on the {:?} hand",
            found.2
        ));
    }
    // Booleans may bind to a float (`value`) or a boolean (`click`) component;
    // the other types must match.
    let want = binding.action.action_type();
    let fits = found.1 == want || (want == ActionType::Boolean && found.1 == ActionType::Float);
    if !fits {
        return Err(format!(
            "{path}: {:?} delivers {:?}, the action {} wants {:?}",
            component,
            found.1,
            binding.action.name(),
            binding.action.action_type()
        ));
    }
    Ok(())
}
