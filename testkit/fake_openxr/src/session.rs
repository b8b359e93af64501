//! The session and its states.

use super::*;

pub(crate) unsafe extern "system" fn create_session(
    _instance: xr::Instance,
    info: *const xr::SessionCreateInfo,
    session: *mut xr::Session,
) -> xr::Result {
    let mut s = state();
    // The Vulkan binding, somewhere on the chain.
    let mut next = unsafe { (*info).next } as *const xr::BaseInStructure;
    let mut binding = None;
    while !next.is_null() {
        unsafe {
            if (*next).ty == xr::StructureType::GRAPHICS_BINDING_VULKAN_KHR {
                binding = Some(*(next as *const xr::GraphicsBindingVulkanKHR));
            }
            next = (*next).next;
        }
    }
    let Some(binding) = binding else {
        log("a session without a Vulkan binding");
        return xr::Result::ERROR_GRAPHICS_DEVICE_INVALID;
    };
    let v = match vulkan(&mut s) {
        Ok(v) => v,
        Err(e) => return e,
    };
    unsafe {
        let instance = ash::Instance::load(
            v.entry.static_fn(),
            vk::Instance::from_raw(binding.instance as u64),
        );
        let device = ash::Device::load(
            instance.fp_v1_0(),
            vk::Device::from_raw(binding.device as u64),
        );
        v.physical = vk::PhysicalDevice::from_raw(binding.physical_device as u64);
        v.instance = Some(instance);
        v.device = Some(device);
    }
    let h = s.handle();
    s.session = h;
    s.push(&[xr::SessionState::IDLE, xr::SessionState::READY]);
    // XR_EXT_user_presence: the state at the session's creation.
    if s.extensions.iter().any(|e| e == USER_PRESENCE) {
        s.events.push_back(Event::UserPresent(true));
    }
    log("session made");
    unsafe { *session = xr::Session::from_raw(h) };
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn destroy_session(_session: xr::Session) -> xr::Result {
    let mut s = state();
    s.running = false;
    log("session destroyed");
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn begin_session(
    _session: xr::Session,
    _info: *const xr::SessionBeginInfo,
) -> xr::Result {
    let mut s = state();
    s.running = true;
    s.push(&[
        xr::SessionState::SYNCHRONIZED,
        xr::SessionState::VISIBLE,
        xr::SessionState::FOCUSED,
    ]);
    log("session begun");
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn end_session(_session: xr::Session) -> xr::Result {
    let mut s = state();
    s.running = false;
    s.push(&[xr::SessionState::IDLE, xr::SessionState::EXITING]);
    log("session ended");
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn request_exit_session(_session: xr::Session) -> xr::Result {
    let mut s = state();
    if !s.running {
        return xr::Result::ERROR_SESSION_NOT_RUNNING;
    }
    s.push(&[xr::SessionState::STOPPING]);
    log("exit requested by the app");
    xr::Result::SUCCESS
}
