//! The loader negotiation and the table of entry points the loader asks for by name.

use super::*;

#[unsafe(no_mangle)]
pub unsafe extern "system" fn xrNegotiateLoaderRuntimeInterface(
    info: *const xr::NegotiateLoaderInfo,
    request: *mut xr::NegotiateRuntimeRequest,
) -> xr::Result {
    unsafe {
        if info.is_null() || request.is_null() {
            return xr::Result::ERROR_INITIALIZATION_FAILED;
        }
        let info = &*info;
        let request = &mut *request;
        request.runtime_interface_version = 1;
        request.runtime_api_version = info.max_api_version;
        request.get_instance_proc_addr = Some(get_instance_proc_addr);
    }
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn unsupported() -> xr::Result {
    xr::Result::ERROR_FUNCTION_UNSUPPORTED
}

macro_rules! table {
    ($name:expr, $( $xr:literal => $f:ident ),* $(,)?) => {
        match $name {
            $( $xr => Some(unsafe { std::mem::transmute::<*const (), unsafe extern "system" fn()>($f as *const ()) }), )*
            _ => None,
        }
    };
}

pub(crate) unsafe extern "system" fn get_instance_proc_addr(
    _instance: xr::Instance,
    name: *const c_char,
    function: *mut Option<xr::pfn::VoidFunction>,
) -> xr::Result {
    let name = unsafe { cstr(name) };
    let f = table!(name,
        "xrGetInstanceProcAddr" => get_instance_proc_addr,
        "xrEnumerateInstanceExtensionProperties" => enumerate_instance_extension_properties,
        "xrEnumerateApiLayerProperties" => enumerate_api_layer_properties,
        "xrCreateInstance" => create_instance,
        "xrDestroyInstance" => ok1,
        "xrGetInstanceProperties" => get_instance_properties,
        "xrPollEvent" => poll_event,
        "xrResultToString" => result_to_string,
        "xrStructureTypeToString" => structure_type_to_string,
        "xrGetSystem" => get_system,
        "xrGetSystemProperties" => get_system_properties,
        "xrEnumerateEnvironmentBlendModes" => enumerate_environment_blend_modes,
        "xrCreateSession" => create_session,
        "xrDestroySession" => destroy_session,
        "xrEnumerateReferenceSpaces" => enumerate_reference_spaces,
        "xrCreateReferenceSpace" => create_reference_space,
        "xrGetReferenceSpaceBoundsRect" => get_reference_space_bounds_rect,
        "xrCreateActionSpace" => create_action_space,
        "xrLocateSpace" => locate_space,
        "xrDestroySpace" => destroy_space,
        "xrEnumerateViewConfigurations" => enumerate_view_configurations,
        "xrGetViewConfigurationProperties" => get_view_configuration_properties,
        "xrEnumerateViewConfigurationViews" => enumerate_view_configuration_views,
        "xrEnumerateSwapchainFormats" => enumerate_swapchain_formats,
        "xrCreateSwapchain" => create_swapchain,
        "xrDestroySwapchain" => ok1,
        "xrEnumerateSwapchainImages" => enumerate_swapchain_images,
        "xrAcquireSwapchainImage" => acquire_swapchain_image,
        "xrWaitSwapchainImage" => ok2,
        "xrReleaseSwapchainImage" => ok2,
        "xrBeginSession" => begin_session,
        "xrEndSession" => end_session,
        "xrRequestExitSession" => request_exit_session,
        "xrWaitFrame" => wait_frame,
        "xrBeginFrame" => ok2,
        "xrEndFrame" => end_frame,
        "xrLocateViews" => locate_views,
        "xrStringToPath" => string_to_path,
        "xrPathToString" => path_to_string,
        "xrCreateActionSet" => create_action_set,
        "xrDestroyActionSet" => ok1,
        "xrCreateAction" => create_action,
        "xrDestroyAction" => ok1,
        "xrSuggestInteractionProfileBindings" => suggest_interaction_profile_bindings,
        "xrAttachSessionActionSets" => attach_session_action_sets,
        "xrGetCurrentInteractionProfile" => get_current_interaction_profile,
        "xrGetActionStateBoolean" => get_action_state_boolean,
        "xrGetActionStateFloat" => get_action_state_float,
        "xrGetActionStateVector2f" => get_action_state_vector2f,
        "xrGetActionStatePose" => get_action_state_pose,
        "xrSyncActions" => ok2,
        "xrApplyHapticFeedback" => apply_haptic_feedback,
        "xrStopHapticFeedback" => ok2,
        "xrGetVulkanGraphicsRequirements2KHR" => get_vulkan_graphics_requirements2,
        "xrCreateVulkanInstanceKHR" => create_vulkan_instance,
        "xrGetVulkanGraphicsDevice2KHR" => get_vulkan_graphics_device2,
        "xrCreateVulkanDeviceKHR" => create_vulkan_device,
    );
    unsafe {
        *function = Some(f.unwrap_or_else(|| {
            std::mem::transmute::<*const (), unsafe extern "system" fn()>(unsupported as *const ())
        }));
    }
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn ok1(_: u64) -> xr::Result {
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn ok2(_: u64, _: *const c_void) -> xr::Result {
    xr::Result::SUCCESS
}
