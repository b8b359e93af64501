//! `XR_KHR_vulkan_enable2`: the Vulkan instance and device made for the app on the driver its loader finds.

use super::*;

pub(crate) unsafe extern "system" fn get_vulkan_graphics_requirements2(
    _instance: xr::Instance,
    _system: xr::SystemId,
    reqs: *mut xr::GraphicsRequirementsVulkanKHR,
) -> xr::Result {
    unsafe {
        (*reqs).min_api_version_supported = xr::Version::new(1, 0, 0);
        (*reqs).max_api_version_supported = xr::Version::new(1, 3, 0);
    }
    xr::Result::SUCCESS
}

pub(crate) fn vulkan(s: &mut State) -> Result<&mut Vulkan, xr::Result> {
    if s.vk.is_none() {
        let entry = unsafe { ash::Entry::load() }.map_err(|e| {
            log(format!("no Vulkan loader: {e}"));
            xr::Result::ERROR_GRAPHICS_DEVICE_INVALID
        })?;
        s.vk = Some(Vulkan {
            entry,
            instance: None,
            device: None,
            physical: vk::PhysicalDevice::null(),
        });
    }
    Ok(s.vk.as_mut().unwrap())
}

/// A Vulkan object made for the app: its handle (or null) and the `VkResult`
/// written where the app asked, and kept when it was made. The OpenXR call
/// itself succeeds either way, as the extension says.
pub(crate) unsafe fn hand_back<T>(
    made: Result<T, vk::Result>,
    raw: impl Fn(&T) -> u64,
    out: *mut *const c_void,
    result: *mut xr::platform::VkResult,
    what: &str,
) -> Option<T> {
    unsafe {
        match made {
            Ok(t) => {
                *out = raw(&t) as _;
                *result = vk::Result::SUCCESS.as_raw();
                log(format!("Vulkan {what} made"));
                Some(t)
            }
            Err(e) => {
                *out = std::ptr::null();
                *result = e.as_raw();
                log(format!("Vulkan {what} failed: {e}"));
                None
            }
        }
    }
}

pub(crate) unsafe extern "system" fn create_vulkan_instance(
    _instance: xr::Instance,
    info: *const xr::VulkanInstanceCreateInfoKHR,
    out: *mut xr::platform::VkInstance,
    result: *mut xr::platform::VkResult,
) -> xr::Result {
    let mut s = state();
    let v = match vulkan(&mut s) {
        Ok(v) => v,
        Err(e) => return e,
    };
    unsafe {
        let create = &*((*info).vulkan_create_info as *const vk::InstanceCreateInfo);
        let made = v.entry.create_instance(create, None);
        v.instance = hand_back(made, |i| i.handle().as_raw(), out, result, "instance");
    }
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn get_vulkan_graphics_device2(
    _instance: xr::Instance,
    info: *const xr::VulkanGraphicsDeviceGetInfoKHR,
    out: *mut xr::platform::VkPhysicalDevice,
) -> xr::Result {
    let mut s = state();
    let v = match vulkan(&mut s) {
        Ok(v) => v,
        Err(e) => return e,
    };
    unsafe {
        let handle = vk::Instance::from_raw((*info).vulkan_instance as u64);
        let instance = ash::Instance::load(v.entry.static_fn(), handle);
        let Some(first) = instance
            .enumerate_physical_devices()
            .ok()
            .and_then(|d| d.first().copied())
        else {
            log("no Vulkan device");
            return xr::Result::ERROR_GRAPHICS_DEVICE_INVALID;
        };
        let name = instance
            .get_physical_device_properties(first)
            .device_name_as_c_str()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        log(format!("Vulkan device {name}"));
        v.physical = first;
        if v.instance.is_none() {
            v.instance = Some(instance);
        }
        *out = first.as_raw() as _;
    }
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn create_vulkan_device(
    _instance: xr::Instance,
    info: *const xr::VulkanDeviceCreateInfoKHR,
    out: *mut xr::platform::VkDevice,
    result: *mut xr::platform::VkResult,
) -> xr::Result {
    let mut s = state();
    let v = match vulkan(&mut s) {
        Ok(v) => v,
        Err(e) => return e,
    };
    let Some(instance) = v.instance.as_ref() else {
        return xr::Result::ERROR_CALL_ORDER_INVALID;
    };
    unsafe {
        let info = &*info;
        let physical = vk::PhysicalDevice::from_raw(info.vulkan_physical_device as u64);
        let create = &*(info.vulkan_create_info as *const vk::DeviceCreateInfo);
        let made = instance.create_device(physical, create, None);
        v.device = hand_back(made, |d| d.handle().as_raw(), out, result, "device");
    }
    xr::Result::SUCCESS
}
