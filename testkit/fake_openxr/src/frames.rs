//! Swapchains of real Vulkan images, frame timing and views.

use super::*;

pub(crate) unsafe extern "system" fn enumerate_swapchain_formats(
    _session: xr::Session,
    cap: u32,
    count: *mut u32,
    out: *mut i64,
) -> xr::Result {
    let formats = [
        vk::Format::R8G8B8A8_SRGB.as_raw() as i64,
        vk::Format::B8G8R8A8_SRGB.as_raw() as i64,
    ];
    unsafe { fill(cap, count, out, &formats) }
}

pub(crate) unsafe extern "system" fn create_swapchain(
    _session: xr::Session,
    info: *const xr::SwapchainCreateInfo,
    swapchain: *mut xr::Swapchain,
) -> xr::Result {
    let mut s = state();
    let info = unsafe { &*info };
    let Some(v) = s.vk.as_ref() else {
        return xr::Result::ERROR_CALL_ORDER_INVALID;
    };
    let (Some(instance), Some(device)) = (v.instance.as_ref(), v.device.as_ref()) else {
        return xr::Result::ERROR_CALL_ORDER_INVALID;
    };
    let mut images = Vec::new();
    for _ in 0..3 {
        let create = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(vk::Format::from_raw(info.format as i32))
            .extent(vk::Extent3D {
                width: info.width,
                height: info.height,
                depth: 1,
            })
            .mip_levels(info.mip_count.max(1))
            .array_layers(info.array_size.max(1))
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(
                vk::ImageUsageFlags::COLOR_ATTACHMENT
                    | vk::ImageUsageFlags::TRANSFER_DST
                    | vk::ImageUsageFlags::TRANSFER_SRC
                    | vk::ImageUsageFlags::SAMPLED,
            )
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        let made = unsafe {
            device.create_image(&create, None).and_then(|image| {
                let req = device.get_image_memory_requirements(image);
                let props = instance.get_physical_device_memory_properties(v.physical);
                let ty = (0..props.memory_type_count)
                    .find(|&i| {
                        req.memory_type_bits & (1 << i) != 0
                            && props.memory_types[i as usize]
                                .property_flags
                                .contains(vk::MemoryPropertyFlags::DEVICE_LOCAL)
                    })
                    .or_else(|| {
                        (0..props.memory_type_count).find(|&i| req.memory_type_bits & (1 << i) != 0)
                    })
                    .unwrap_or(0);
                let memory = device.allocate_memory(
                    &vk::MemoryAllocateInfo::default()
                        .allocation_size(req.size)
                        .memory_type_index(ty),
                    None,
                )?;
                device.bind_image_memory(image, memory, 0)?;
                Ok(image)
            })
        };
        match made {
            Ok(i) => images.push(i),
            Err(e) => {
                log(format!("swapchain image failed: {e}"));
                return xr::Result::ERROR_RUNTIME_FAILURE;
            }
        }
    }
    let h = s.handle();
    log(format!(
        "swapchain {}x{}, {} layers, format {}",
        info.width, info.height, info.array_size, info.format
    ));
    s.swapchains.insert(h, Swapchain { images, next: 0 });
    unsafe { *swapchain = xr::Swapchain::from_raw(h) };
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn enumerate_swapchain_images(
    swapchain: xr::Swapchain,
    cap: u32,
    count: *mut u32,
    out: *mut xr::SwapchainImageBaseHeader,
) -> xr::Result {
    let s = state();
    let Some(sc) = s.swapchains.get(&swapchain.into_raw()) else {
        return xr::Result::ERROR_HANDLE_INVALID;
    };
    let out = out as *mut xr::SwapchainImageVulkanKHR;
    unsafe {
        fill_each(cap, count, out, sc.images.len(), |i, o| {
            o.image = sc.images[i].as_raw()
        })
    }
}

pub(crate) unsafe extern "system" fn acquire_swapchain_image(
    swapchain: xr::Swapchain,
    _info: *const c_void,
    index: *mut u32,
) -> xr::Result {
    let mut s = state();
    let Some(sc) = s.swapchains.get_mut(&swapchain.into_raw()) else {
        return xr::Result::ERROR_HANDLE_INVALID;
    };
    unsafe { *index = sc.next as u32 };
    sc.next = (sc.next + 1) % sc.images.len();
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn wait_frame(
    _session: xr::Session,
    _info: *const c_void,
    frame: *mut xr::FrameState,
) -> xr::Result {
    std::thread::sleep(Duration::from_millis(5));
    let mut s = state();
    s.frame += 1;
    let f = s.frame;
    if let Some((a, b)) = s.script.away {
        use xr::SessionState as S;
        // With the sensor and the app listening to it, the session stays
        // FOCUSED and only the presence event says so.
        let sensor = s.script.presence_sensor && s.extensions.iter().any(|e| e == USER_PRESENCE);
        if f == a {
            log(format!("frame {f}: the headset is taken off"));
            if sensor {
                s.events.push_back(Event::UserPresent(false));
            } else {
                s.push(&[S::VISIBLE, S::SYNCHRONIZED]);
            }
        }
        if f == b {
            log(format!("frame {f}: the headset is put back on"));
            if sensor {
                s.events.push_back(Event::UserPresent(true));
            } else {
                s.push(&[S::VISIBLE, S::FOCUSED]);
            }
        }
    }
    if s.script.exit == Some(f) && s.running {
        log(format!("frame {f}: the runtime ends the session"));
        s.push(&[xr::SessionState::STOPPING]);
    }
    unsafe {
        let fs = &mut *frame;
        fs.predicted_display_time = s.now();
        fs.predicted_display_period = xr::Duration::from_nanos(11_111_111);
        fs.should_render = xr::TRUE;
    }
    xr::Result::SUCCESS
}

pub(crate) unsafe extern "system" fn end_frame(
    _session: xr::Session,
    info: *const xr::FrameEndInfo,
) -> xr::Result {
    let mut s = state();
    s.submitted += 1;
    let layers = unsafe { (*info).layer_count };
    if s.submitted == 1 || s.submitted % 50 == 0 {
        log(format!(
            "frame {} submitted with {layers} layer(s) (frame {})",
            s.submitted, s.frame
        ));
    }
    xr::Result::SUCCESS
}
