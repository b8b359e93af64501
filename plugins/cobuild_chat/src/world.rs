//! The chat panel in the world (VR): the same contents as the docked panel, plus
//! a keypad, rendered by egui into a texture on a quad that stays where it was
//! put or follows an entity (the left controller).
//!
//! A controller ray ([`PointAt`] from a pointer that is not the mouse) that hits
//! the quad becomes egui input for the panel's context: the hit's UV becomes the
//! pointer position ([`uv_to_egui`]), `press` a click of the primary button. The
//! ray stops at the panel (a [`RayBlocked`] to the pointer): it does not also select the element
//! behind it.

use bevy::asset::RenderAssetUsages;
use bevy::camera::RenderTarget;
use bevy::camera::visibility::RenderLayers;
use bevy::ecs::schedule::ScheduleLabel;
use bevy::prelude::*;
use bevy::render::render_resource::{Extent3d, TextureDimension, TextureFormat, TextureUsages};
use bevy_egui::input::EguiInputEvent;
use bevy_egui::{EguiContext, EguiSchedule, egui};
use cobuild_dialogue::Dialogue;
use cobuild_pointer::{PointAt, PointerSource, RayBlocked};

use crate::{ChatState, chat_contents};

/// The schedule the world-space panel's egui pass runs in.
#[derive(ScheduleLabel, Clone, Debug, PartialEq, Eq, Hash)]
pub struct WorldChatPass;

/// A chat panel in the world: a quad of `size` metres (in its local XY plane,
/// facing +Z) showing an egui context rendered into a texture of `pixels`
/// texels, laid out in `pixels / texels_per_point` egui points.
#[derive(Component, Clone, Debug)]
pub struct WorldChatPanel {
    pub size: Vec2,
    pub pixels: UVec2,
    /// Texels per egui point (the context's zoom): above 1 the text is drawn
    /// with more texels per letter, for a headset that magnifies it.
    pub texels_per_point: f32,
    /// The entity with the panel's `EguiContext` (its image camera).
    pub context: Entity,
}

/// Capitals are about 0.7 em tall in egui's fonts (Ubuntu Light 0.69, Hack 0.73).
pub const CAP_HEIGHT_EM: f32 = 0.7;

/// How text on a world panel reads from an eye looking at it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Legibility {
    /// The angle a capital letter subtends, in arcminutes (ISO 9241-3 asks for
    /// at least 16, 20–22 preferred).
    pub cap_arcmin: f32,
    /// How many texels of the panel's texture a capital letter is tall (ISO
    /// 9241-3's preferred character matrix is 7×9).
    pub cap_texels: f32,
}

impl WorldChatPanel {
    /// The texels per point a panel starts with.
    pub const TEXELS_PER_POINT: f32 = 1.5;

    /// The panel's layout size in egui points.
    pub fn points(&self) -> Vec2 {
        self.pixels.as_vec2() / self.texels_per_point.max(f32::EPSILON)
    }

    /// Text of `font_points` (egui points, the em) seen straight on from
    /// `distance` metres.
    pub fn legibility(&self, font_points: f32, distance: f32) -> Legibility {
        let cap_texels = font_points * CAP_HEIGHT_EM * self.texels_per_point;
        let metres = cap_texels * self.size.y / self.pixels.y.max(1) as f32;
        let arc = 2.0 * (metres / 2.0 / distance.max(f32::EPSILON)).atan();
        Legibility {
            cap_arcmin: arc.to_degrees() * 60.0,
            cap_texels,
        }
    }
}

/// Where a world panel is: where it was put, or following an entity (the left
/// controller) at an offset.
#[derive(Component, Clone, Copy, Debug, Default)]
pub enum PanelAnchor {
    #[default]
    Fixed,
    Follow { target: Entity, offset: Transform },
}

/// Puts the world panels at `at`, fixed there (a VR worker's grip moving
/// it, the panel brought within reach): the chat keeps its panels, others ask.
#[derive(Message, Clone, Copy, Debug, PartialEq)]
pub struct PlacePanel {
    pub at: Transform,
}

/// Marks the camera that renders a world panel's egui context.
#[derive(Component)]
pub struct WorldChatContext;

/// Spawns a world panel at `at`; returns the quad entity.
pub fn spawn_world_panel(
    commands: &mut Commands,
    images: &mut Assets<Image>,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
    at: Transform,
    size: Vec2,
    pixels: UVec2,
) -> Entity {
    let mut image = Image::new_fill(
        Extent3d {
            width: pixels.x.max(1),
            height: pixels.y.max(1),
            depth_or_array_layers: 1,
        },
        TextureDimension::D2,
        &[0, 0, 0, 0],
        TextureFormat::Rgba8UnormSrgb,
        RenderAssetUsages::default(),
    );
    image.texture_descriptor.usage |= TextureUsages::RENDER_ATTACHMENT;
    let image = images.add(image);
    let context = commands
        .spawn((
            Name::new("World chat panel (egui)"),
            WorldChatContext,
            Camera3d::default(),
            Camera {
                order: -1,
                ..default()
            },
            RenderLayers::none(),
            RenderTarget::Image(image.clone().into()),
            EguiSchedule::new(WorldChatPass),
        ))
        .id();
    commands
        .spawn((
            Name::new("World chat panel"),
            WorldChatPanel {
                size,
                pixels,
                texels_per_point: WorldChatPanel::TEXELS_PER_POINT,
                context,
            },
            PanelAnchor::Fixed,
            Mesh3d(meshes.add(Rectangle::new(size.x, size.y))),
            MeshMaterial3d(materials.add(StandardMaterial {
                base_color_texture: Some(image),
                alpha_mode: AlphaMode::Blend,
                unlit: true,
                double_sided: true,
                cull_mode: None,
                ..default()
            })),
            at,
        ))
        .id()
}

/// Where a ray meets a panel: its distance and the UV of the hit, (0, 0) at the
/// top left and (1, 1) at the bottom right; `None` if it misses or runs away
/// from it. The panel is its local XY plane, `size` metres, centred.
pub fn ray_panel_hit(ray: Ray3d, panel: &GlobalTransform, size: Vec2) -> Option<(f32, Vec2)> {
    let inv = panel.to_matrix().inverse();
    let o = inv.transform_point3(ray.origin);
    let d = inv.transform_vector3(*ray.direction);
    if d.z.abs() < 1e-9 {
        return None;
    }
    let t_local = -o.z / d.z;
    if t_local <= 0.0 {
        return None;
    }
    let p = o + d * t_local;
    let uv = Vec2::new(p.x / size.x + 0.5, 0.5 - p.y / size.y);
    if !(0.0..=1.0).contains(&uv.x) || !(0.0..=1.0).contains(&uv.y) {
        return None;
    }
    let world_hit = panel.transform_point(p);
    Some((ray.origin.distance(world_hit), uv))
}

/// A UV on the panel as an egui position (logical points).
pub fn uv_to_egui(uv: Vec2, pixels: UVec2, pixels_per_point: f32) -> egui::Pos2 {
    let scale = pixels_per_point.max(f32::EPSILON);
    egui::pos2(
        uv.x * pixels.x as f32 / scale,
        uv.y * pixels.y as f32 / scale,
    )
}

pub(crate) fn build(app: &mut App) {
    app.add_message::<EguiInputEvent>()
        .add_message::<PointAt>()
        .add_message::<RayBlocked>()
        .add_message::<PlacePanel>();
    app.add_systems(
        Update,
        (follow_anchors, panel_pointer)
            .chain()
            .in_set(crate::ChatSystems::Panel),
    );
    // After the input systems of a frame (VR's among them) asked.
    app.add_systems(Update, place_panels.in_set(crate::ChatSystems::Input));
    app.add_systems(
        WorldChatPass,
        world_chat_ui.run_if(resource_exists::<Dialogue>),
    );
}

fn place_panels(
    mut asks: MessageReader<PlacePanel>,
    mut panels: Query<(&mut PanelAnchor, &mut Transform), With<WorldChatPanel>>,
) {
    let Some(last) = asks.read().last() else { return };
    for (mut anchor, mut t) in &mut panels {
        *anchor = PanelAnchor::Fixed;
        *t = last.at;
    }
}

fn follow_anchors(
    mut panels: Query<(&PanelAnchor, &mut Transform), With<WorldChatPanel>>,
    targets: Query<&GlobalTransform, Without<WorldChatPanel>>,
) {
    for (anchor, mut t) in &mut panels {
        if let PanelAnchor::Follow { target, offset } = anchor
            && let Ok(g) = targets.get(*target)
        {
            *t = Transform::from_matrix(g.to_matrix() * offset.to_matrix());
        }
    }
}

/// Controller rays on a panel become egui pointer events for its context.
fn panel_pointer(
    mut rays: MessageReader<PointAt>,
    panels: Query<(&WorldChatPanel, &GlobalTransform)>,
    mut contexts: Query<&mut EguiContext, Without<WorldChatPanel>>,
    mut blocked: MessageWriter<RayBlocked>,
    mut out: MessageWriter<EguiInputEvent>,
) {
    for at in rays.read() {
        if at.pointer == PointerSource::Mouse {
            continue;
        }
        let nearest = panels
            .iter()
            .filter_map(|(p, g)| ray_panel_hit(at.ray, g, p.size).map(|(d, uv)| (d, uv, p)))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let Some((distance, uv, panel)) = nearest else {
            continue;
        };
        blocked.write(RayBlocked { pointer: at.pointer, distance });
        let ppp = contexts
            .get_mut(panel.context)
            .map(|mut c| c.get_mut().pixels_per_point())
            .unwrap_or(panel.texels_per_point);
        let pos = uv_to_egui(uv, panel.pixels, ppp);
        out.write(EguiInputEvent {
            context: panel.context,
            event: egui::Event::PointerMoved(pos),
        });
        if at.press {
            for pressed in [true, false] {
                out.write(EguiInputEvent {
                    context: panel.context,
                    event: egui::Event::PointerButton {
                        pos,
                        button: egui::PointerButton::Primary,
                        pressed,
                        modifiers: egui::Modifiers::default(),
                    },
                });
            }
        }
    }
}

/// What a world panel drew last frame (on its context's entity): where its
/// Approve button is, in egui points, for ray hints and for tests that press
/// it; how big its text is, for legibility checks.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct WorldPanelLayout {
    pub approve: Option<egui::Rect>,
    pub text: crate::TextSizes,
}

fn world_chat_ui(
    mut commands: Commands,
    mut contexts: Query<(Entity, &mut EguiContext), With<WorldChatContext>>,
    mut chat: ResMut<ChatState>,
    dialogue: Res<Dialogue>,
    settings: Res<crate::ChatSettings>,
    voice: Option<Res<cobuild_voice::VoiceStatus>>,
    time: Res<Time>,
    mut out: crate::ChatOut,
    panels: Query<&WorldChatPanel>,
) {
    let mut actions = Vec::new();
    let now = time.elapsed();
    for (entity, mut ctx) in &mut contexts {
        let ctx = ctx.get_mut().clone();
        // The panel's texels per point, as egui's zoom (from the next pass on).
        if let Some(p) = panels.iter().find(|p| p.context == entity)
            && p.texels_per_point > 0.0
            && ctx.zoom_factor() != p.texels_per_point
        {
            ctx.set_zoom_factor(p.texels_per_point);
        }
        let mut root = crate::viewport_ui(&ctx, "cobuild-world-chat");
        egui::CentralPanel::default().show(&mut root, |ui| {
            let a = chat_contents(
                ui,
                &mut chat,
                &dialogue,
                (voice.as_deref(), &settings),
                now,
                true,
            );
            commands.entity(entity).insert(WorldPanelLayout {
                approve: a.approve_rect,
                text: a.text,
            });
            actions.push(a);
        });
    }
    for a in actions {
        a.write(&mut out);
    }
}
