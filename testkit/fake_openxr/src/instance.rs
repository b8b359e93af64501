//! The instance: extensions, layers, properties, events.

use super::*;

pub(crate) const EXTENSIONS: [(&str, u32); 2] = [("XR_KHR_vulkan_enable2", 2), ("XR_EXT_hand_interaction", 1)];
/// Offered only with `FAKE_XR_PRESENCE_SENSOR=1`.
pub(crate) const USER_PRESENCE: &str = "XR_EXT_user_presence";

/// The extensions offered: [`EXTENSIONS`], and the sensor's where scripted.
fn offered() -> Vec<(&'static str, u32)> {
    let mut all = EXTENSIONS.to_vec();
    if state().script.presence_sensor {
        all.push((USER_PRESENCE, 1));
    }
    all
}

pub(crate) unsafe extern "system" fn enumerate_instance_extension_properties(
    _layer: *const c_char,
    cap: u32,
    count: *mut u32,
    out: *mut xr::ExtensionProperties,
) -> xr::Result {
    let offered = offered();
    unsafe {
        fill_each(cap, count, out, offered.len(), |i, p| {
            write_cstr(&mut p.extension_name, offered[i].0);
            p.extension_version = offered[i].1;
        })
    }
}

pub(crate) unsafe extern "system" fn enumerate_api_layer_properties(
    _cap: u32,
    count: *mut u32,
    _out: *mut c_void,
) -> xr::Result {
    unsafe { *count = 0 };
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn create_instance(
    info: *const xr::InstanceCreateInfo,
    instance: *mut xr::Instance,
) -> xr::Result {
    unsafe {
        let info = &*info;
        let mut enabled = Vec::new();
        let offered = offered();
        for i in 0..info.enabled_extension_count as usize {
            let e = cstr(*info.enabled_extension_names.add(i));
            if !offered.iter().any(|(n, _)| *n == e) {
                log(format!("refused extension {e}"));
                return xr::Result::ERROR_EXTENSION_NOT_PRESENT;
            }
            enabled.push(e.to_owned());
        }
        enabled.sort();
        log(format!("extensions enabled: {}", enabled.join(" ")));
        state().extensions = enabled;
        let app = cstr(info.application_info.application_name.as_ptr());
        log(format!("instance for {app:?}"));
        *instance = xr::Instance::from_raw(1);
    }
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn get_instance_properties(
    _instance: xr::Instance,
    props: *mut xr::InstanceProperties,
) -> xr::Result {
    unsafe {
        let p = &mut *props;
        p.runtime_version = xr::Version::new(0, 1, 0);
        write_cstr(&mut p.runtime_name, "Cobuild fake OpenXR");
    }
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn result_to_string(
    _instance: xr::Instance,
    value: xr::Result,
    buffer: *mut c_char,
) -> xr::Result {
    unsafe { write_name(buffer, xr::MAX_RESULT_STRING_SIZE, &format!("XR_{value:?}")) }
}

pub(crate) unsafe extern "system" fn structure_type_to_string(
    _instance: xr::Instance,
    value: xr::StructureType,
    buffer: *mut c_char,
) -> xr::Result {
    unsafe {
        write_name(
            buffer,
            xr::MAX_STRUCTURE_NAME_SIZE,
            &format!("XR_TYPE_{value:?}"),
        )
    }
}

pub(crate) unsafe extern "system" fn poll_event(
    _instance: xr::Instance,
    buffer: *mut xr::EventDataBuffer,
) -> xr::Result {
    let mut s = state();
    let Some(next) = s.events.pop_front() else {
        return xr::Result::EVENT_UNAVAILABLE;
    };
    let session = xr::Session::from_raw(s.session);
    match next {
        Event::State(state) => {
            log(format!("session state {state:?}"));
            let event = xr::EventDataSessionStateChanged {
                ty: xr::EventDataSessionStateChanged::TYPE,
                next: std::ptr::null(),
                session,
                state,
                time: s.now(),
            };
            unsafe { std::ptr::write(buffer as *mut xr::EventDataSessionStateChanged, event) };
        }
        Event::UserPresent(present) => {
            log(format!("user presence {}", if present { "present" } else { "absent" }));
            let event = xr::EventDataUserPresenceChangedEXT {
                ty: xr::EventDataUserPresenceChangedEXT::TYPE,
                next: std::ptr::null(),
                session,
                is_user_present: present.into(),
            };
            unsafe { std::ptr::write(buffer as *mut xr::EventDataUserPresenceChangedEXT, event) };
        }
    }
    xr::Result::SUCCESS
}
