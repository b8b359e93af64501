//! Paths, action sets, actions, suggested bindings and the hands' inputs and haptics.

use super::*;

pub(crate) unsafe extern "system" fn string_to_path(
    _instance: xr::Instance,
    string: *const c_char,
    path: *mut xr::Path,
) -> xr::Result {
    let p = unsafe { cstr(string) }.to_owned();
    if !p.starts_with('/') {
        return xr::Result::ERROR_PATH_FORMAT_INVALID;
    }
    let h = state().path(&p);
    unsafe { *path = xr::Path::from_raw(h) };
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn path_to_string(
    _instance: xr::Instance,
    path: xr::Path,
    cap: u32,
    count: *mut u32,
    buffer: *mut c_char,
) -> xr::Result {
    let s = state();
    let p = s.path_str(path).to_owned();
    let bytes: Vec<c_char> = p.bytes().map(|b| b as c_char).chain([0]).collect();
    unsafe { fill(cap, count, buffer, &bytes) }
}

pub(crate) unsafe extern "system" fn create_action_set(
    _instance: xr::Instance,
    _info: *const c_void,
    set: *mut xr::ActionSet,
) -> xr::Result {
    let h = state().handle();
    unsafe { *set = xr::ActionSet::from_raw(h) };
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn create_action(
    _set: xr::ActionSet,
    info: *const xr::ActionCreateInfo,
    action: *mut xr::Action,
) -> xr::Result {
    let mut s = state();
    let h = s.handle();
    let name = unsafe { cstr((*info).action_name.as_ptr()) }.to_owned();
    s.actions.insert(h, name);
    unsafe { *action = xr::Action::from_raw(h) };
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn suggest_interaction_profile_bindings(
    _instance: xr::Instance,
    suggested: *const xr::InteractionProfileSuggestedBinding,
) -> xr::Result {
    let mut s = state();
    let sb = unsafe { &*suggested };
    let profile = s.path_str(sb.interaction_profile).to_owned();
    if profile == HAND_INTERACTION && !s.extensions.iter().any(|e| e == "XR_EXT_hand_interaction") {
        log(format!("refused bindings for {profile}: XR_EXT_hand_interaction is not enabled"));
        return xr::Result::ERROR_PATH_UNSUPPORTED;
    }
    let bindings = unsafe {
        std::slice::from_raw_parts(sb.suggested_bindings, sb.count_suggested_bindings as usize)
    };
    let table: Vec<(u64, String)> = bindings
        .iter()
        .map(|b| (b.action.into_raw(), s.path_str(b.binding).to_owned()))
        .collect();
    let mut pairs: Vec<String> = bindings
        .iter()
        .map(|b| {
            format!(
                "{}={}",
                s.actions
                    .get(&b.action.into_raw())
                    .map_or("?", |n| n.as_str()),
                s.path_str(b.binding)
            )
        })
        .collect();
    pairs.sort();
    log(format!(
        "{} bindings for {profile}: {}",
        bindings.len(),
        pairs.join(" ")
    ));
    // A later suggestion for a profile replaces the earlier, as the spec says.
    s.bindings.insert(profile, table);
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn attach_session_action_sets(
    _session: xr::Session,
    info: *const xr::SessionActionSetsAttachInfo,
) -> xr::Result {
    log(format!("{} action set(s) attached", unsafe {
        (*info).count_action_sets
    }));
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn get_current_interaction_profile(
    _session: xr::Session,
    _top: xr::Path,
    out: *mut xr::InteractionProfileState,
) -> xr::Result {
    let mut s = state();
    let profile = s.script.profile.clone();
    let p = s.path(&profile);
    unsafe { (*out).interaction_profile = xr::Path::from_raw(p) };
    xr::Result::SUCCESS
}

/// The action asked about and its hand (empty: both).
pub(crate) fn action_of(s: &State, info: *const xr::ActionStateGetInfo) -> (u64, String) {
    let info = unsafe { &*info };
    (info.action.into_raw(), s.path_str(info.subaction_path).to_owned())
}

pub(crate) unsafe extern "system" fn get_action_state_boolean(
    _session: xr::Session,
    info: *const xr::ActionStateGetInfo,
    out: *mut xr::ActionStateBoolean,
) -> xr::Result {
    let s = state();
    let (action, sub) = action_of(&s, info);
    let active = s.bound(action, &sub).next().is_some();
    let on = s.bound(action, &sub).any(|p| s.held(p));
    unsafe {
        let o = &mut *out;
        o.current_state = on.into();
        o.changed_since_last_sync = xr::FALSE;
        o.last_change_time = s.now();
        o.is_active = active.into();
    }
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn get_action_state_float(
    _session: xr::Session,
    _info: *const xr::ActionStateGetInfo,
    out: *mut xr::ActionStateFloat,
) -> xr::Result {
    unsafe {
        (*out).current_state = 0.0;
        (*out).is_active = xr::FALSE;
    }
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn get_action_state_vector2f(
    _session: xr::Session,
    _info: *const xr::ActionStateGetInfo,
    out: *mut xr::ActionStateVector2f,
) -> xr::Result {
    unsafe {
        (*out).current_state = xr::Vector2f { x: 0.0, y: 0.0 };
        (*out).is_active = xr::FALSE;
    }
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn get_action_state_pose(
    _session: xr::Session,
    info: *const xr::ActionStateGetInfo,
    out: *mut xr::ActionStatePose,
) -> xr::Result {
    let s = state();
    let (action, sub) = action_of(&s, info);
    let active = s.bound(action, &sub).any(|p| p.ends_with("/pose"));
    unsafe { (*out).is_active = active.into() };
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn apply_haptic_feedback(
    _session: xr::Session,
    info: *const xr::HapticActionInfo,
    feedback: *const xr::HapticBaseHeader,
) -> xr::Result {
    let s = state();
    let hand = s.path_str(unsafe { (*info).subaction_path }).to_owned();
    let action = unsafe { (*info).action.into_raw() };
    if !s.bound(action, &hand).any(|p| p.contains("/output/haptic")) {
        // Nothing to vibrate on this profile (tracked hands).
        return xr::Result::SUCCESS;
    }
    unsafe {
        if (*feedback).ty == xr::StructureType::HAPTIC_VIBRATION {
            let v = &*(feedback as *const xr::HapticVibration);
            log(format!(
                "haptic {hand} amplitude {:.2} for {} ms (frame {})",
                v.amplitude,
                v.duration.as_nanos() / 1_000_000,
                s.frame
            ));
        }
    }
    xr::Result::SUCCESS
}
