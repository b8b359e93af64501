//! The system (the headset): its properties, blend modes, view configurations.

use super::*;

pub(crate) unsafe extern "system" fn get_system(
    _instance: xr::Instance,
    info: *const xr::SystemGetInfo,
    system: *mut xr::SystemId,
) -> xr::Result {
    unsafe {
        if (*info).form_factor != xr::FormFactor::HEAD_MOUNTED_DISPLAY {
            return xr::Result::ERROR_FORM_FACTOR_UNSUPPORTED;
        }
        *system = xr::SystemId::from_raw(1);
    }
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn get_system_properties(
    _instance: xr::Instance,
    _system: xr::SystemId,
    props: *mut xr::SystemProperties,
) -> xr::Result {
    unsafe {
        let p = &mut *props;
        p.system_id = xr::SystemId::from_raw(1);
        p.vendor_id = 0xC0B;
        write_cstr(&mut p.system_name, "Fake headset");
        p.graphics_properties = xr::SystemGraphicsProperties {
            max_swapchain_image_height: 4096,
            max_swapchain_image_width: 4096,
            max_layer_count: 16,
        };
        p.tracking_properties = xr::SystemTrackingProperties {
            orientation_tracking: xr::TRUE,
            position_tracking: xr::TRUE,
        };
    }
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn enumerate_environment_blend_modes(
    _instance: xr::Instance,
    _system: xr::SystemId,
    _view: xr::ViewConfigurationType,
    cap: u32,
    count: *mut u32,
    out: *mut xr::EnvironmentBlendMode,
) -> xr::Result {
    unsafe { fill(cap, count, out, &[xr::EnvironmentBlendMode::OPAQUE]) }
}

pub(crate) unsafe extern "system" fn enumerate_view_configurations(
    _instance: xr::Instance,
    _system: xr::SystemId,
    cap: u32,
    count: *mut u32,
    out: *mut xr::ViewConfigurationType,
) -> xr::Result {
    unsafe {
        fill(
            cap,
            count,
            out,
            &[xr::ViewConfigurationType::PRIMARY_STEREO],
        )
    }
}

pub(crate) unsafe extern "system" fn get_view_configuration_properties(
    _instance: xr::Instance,
    _system: xr::SystemId,
    view: xr::ViewConfigurationType,
    props: *mut xr::ViewConfigurationProperties,
) -> xr::Result {
    unsafe {
        (*props).view_configuration_type = view;
        (*props).fov_mutable = xr::FALSE;
    }
    xr::Result::SUCCESS
}

/// Small eyes: lavapipe renders every pixel on the CPU.
pub(crate) const EYE: (u32, u32) = (320, 240);

pub(crate) unsafe extern "system" fn enumerate_view_configuration_views(
    _instance: xr::Instance,
    _system: xr::SystemId,
    _view: xr::ViewConfigurationType,
    cap: u32,
    count: *mut u32,
    out: *mut xr::ViewConfigurationView,
) -> xr::Result {
    unsafe {
        fill_each(cap, count, out, 2, |_, v| {
            v.recommended_image_rect_width = EYE.0;
            v.recommended_image_rect_height = EYE.1;
            v.max_image_rect_width = 4096;
            v.max_image_rect_height = 4096;
            v.recommended_swapchain_sample_count = 1;
            v.max_swapchain_sample_count = 1;
        })
    }
}
