//! Reference and action spaces, where the head and hands are.

use super::*;

pub(crate) unsafe extern "system" fn enumerate_reference_spaces(
    _session: xr::Session,
    cap: u32,
    count: *mut u32,
    out: *mut xr::ReferenceSpaceType,
) -> xr::Result {
    use xr::ReferenceSpaceType as R;
    unsafe { fill(cap, count, out, &[R::VIEW, R::LOCAL, R::STAGE]) }
}

pub(crate) unsafe extern "system" fn create_reference_space(
    _session: xr::Session,
    info: *const xr::ReferenceSpaceCreateInfo,
    space: *mut xr::Space,
) -> xr::Result {
    let mut s = state();
    let h = s.handle();
    let ty = unsafe { (*info).reference_space_type };
    s.spaces.insert(h, Space::Reference(ty));
    unsafe { *space = xr::Space::from_raw(h) };
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn get_reference_space_bounds_rect(
    _session: xr::Session,
    _ty: xr::ReferenceSpaceType,
    bounds: *mut xr::Extent2Df,
) -> xr::Result {
    unsafe {
        *bounds = xr::Extent2Df {
            width: 4.0,
            height: 4.0,
        }
    };
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn create_action_space(
    _session: xr::Session,
    info: *const xr::ActionSpaceCreateInfo,
    space: *mut xr::Space,
) -> xr::Result {
    let mut s = state();
    let h = s.handle();
    let (action, sub) = unsafe { ((*info).action.into_raw(), (*info).subaction_path) };
    let subaction = s.path_str(sub).to_owned();
    s.spaces.insert(h, Space::Action { action, subaction });
    unsafe { *space = xr::Space::from_raw(h) };
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn locate_space(
    space: xr::Space,
    _base: xr::Space,
    _time: xr::Time,
    location: *mut xr::SpaceLocation,
) -> xr::Result {
    let s = state();
    unsafe {
        let l = &mut *location;
        l.location_flags = xr::SpaceLocationFlags::ORIENTATION_VALID
            | xr::SpaceLocationFlags::POSITION_VALID
            | xr::SpaceLocationFlags::ORIENTATION_TRACKED
            | xr::SpaceLocationFlags::POSITION_TRACKED;
        l.pose = s.pose_of(space.into_raw());
        let next = l.next as *mut xr::SpaceVelocity;
        if !next.is_null() && (*next).ty == xr::StructureType::SPACE_VELOCITY {
            (*next).velocity_flags = xr::SpaceVelocityFlags::EMPTY;
        }
    }
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn destroy_space(space: xr::Space) -> xr::Result {
    state().spaces.remove(&space.into_raw());
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn locate_views(
    _session: xr::Session,
    _info: *const xr::ViewLocateInfo,
    view_state: *mut xr::ViewState,
    cap: u32,
    count: *mut u32,
    views: *mut xr::View,
) -> xr::Result {
    unsafe {
        (*view_state).view_state_flags = xr::ViewStateFlags::ORIENTATION_VALID
            | xr::ViewStateFlags::POSITION_VALID
            | xr::ViewStateFlags::ORIENTATION_TRACKED
            | xr::ViewStateFlags::POSITION_TRACKED;
        fill_each(cap, count, views, 2, |i, v| {
            let dx = if i == 0 { -0.032 } else { 0.032 };
            v.pose = xr::Posef {
                position: xr::Vector3f {
                    x: HEAD.0 + dx,
                    y: HEAD.1,
                    z: HEAD.2,
                },
                ..IDENTITY
            };
            v.fov = xr::Fovf {
                angle_left: -0.8,
                angle_right: 0.8,
                angle_up: 0.7,
                angle_down: -0.7,
            };
        })
    }
}
