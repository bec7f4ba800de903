//! A ray-casting renderer: each pixel's ray against every cuboid (slab test in the box's own
//! frame) and the table plane. Colour is Lambert-shaded rgb8; depth is the exact camera-frame
//! z in millimetres (16UC1, 0 = no return), as an aligned RealSense depth image.

use manigraph_perception::geometry::OrientedBox;
use nalgebra::{UnitQuaternion, Vector3};

use crate::hand_model::camera_parts;
use crate::scene::{Camera, Entity, SceneState, camera_box};

/// Half extents of the table top (world x, y; metres) around its centre.
pub(crate) const TABLE_HALF: [f64; 2] = [0.45, 0.35];
pub(crate) const TABLE_CENTRE_Y: f64 = 0.1;
/// How a frame looks apart from its geometry (randomised for training data).
#[derive(Debug, Clone, PartialEq)]
pub struct RenderStyle {
    /// Direction towards the light, world frame.
    pub light: [f64; 3],
    /// Share of the colour lit whatever the normal.
    pub ambient: f64,
    pub table_color: [f64; 3],
    /// Strength of the table's grain texture.
    pub table_grain: f64,
    pub background: [u8; 3],
    /// Gaussian pixel noise (standard deviation in 0-255 units; 0 = none).
    pub pixel_noise: f64,
    pub noise_seed: u64,
}

impl Default for RenderStyle {
    fn default() -> Self {
        Self {
            light: [0.3, -0.4, 1.0],
            ambient: 0.35,
            table_color: [170.0, 130.0, 90.0],
            table_grain: 0.06,
            background: [40, 44, 52],
            pixel_noise: 0.0,
            noise_seed: 0,
        }
    }
}
/// Farthest depth a D4xx reports usefully here (metres).
const MAX_DEPTH_M: f64 = 3.0;

/// One rendered frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderedFrame {
    pub width: u32,
    pub height: u32,
    /// rgb8, row-major.
    pub color: Vec<u8>,
    /// Millimetres, row-major, 0 where no surface is within range.
    pub depth_mm: Vec<u16>,
    /// Pixels where each entity is the nearest surface (occlusion), by entity index.
    pub visible_pixels: Vec<u32>,
}

struct CastBox {
    /// The entity it belongs to (the hand has several boxes).
    owner: usize,
    /// Pixel rectangle `[u0, v0, u1, v1]` (inclusive) that holds its projection: pixels
    /// outside skip the slab test.
    pixels: [usize; 4],
    /// Camera -> box rotation (the transpose of the box's rotation).
    to_local: UnitQuaternion<f64>,
    from_local: UnitQuaternion<f64>,
    origin_local: Vector3<f64>,
    half: Vector3<f64>,
    color: [f64; 3],
}

impl CastBox {
    fn new(b: &OrientedBox, entity: &Entity, owner: usize, camera: &Camera) -> Self {
        let [x, y, z, w] = b.rotation;
        let from_local = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let to_local = from_local.inverse();
        let centre = Vector3::from(b.center);
        Self {
            owner,
            pixels: pixel_bounds(b, &from_local, camera),
            origin_local: to_local * (-centre),
            to_local,
            from_local,
            half: Vector3::from(b.size) / 2.0,
            color: entity.color.map(f64::from),
        }
    }

    /// Nearest hit along `direction` (camera frame, z = 1) and the camera-frame normal.
    fn hit(&self, direction: &Vector3<f64>) -> Option<(f64, Vector3<f64>)> {
        let d = self.to_local * direction;
        let o = self.origin_local;
        let (mut near, mut far) = (f64::NEG_INFINITY, f64::INFINITY);
        let mut axis = 0;
        let mut sign = 1.0;
        for i in 0..3 {
            if d[i].abs() < 1e-12 {
                if o[i].abs() > self.half[i] {
                    return None;
                }
                continue;
            }
            let t0 = (-self.half[i] - o[i]) / d[i];
            let t1 = (self.half[i] - o[i]) / d[i];
            let (lo, hi, entering_sign) = if t0 < t1 {
                (t0, t1, -1.0)
            } else {
                (t1, t0, 1.0)
            };
            if lo > near {
                near = lo;
                axis = i;
                sign = entering_sign;
            }
            far = far.min(hi);
            if near > far {
                return None;
            }
        }
        if near <= 0.0 {
            return None;
        }
        let mut normal = Vector3::zeros();
        normal[axis] = sign;
        Some((near, self.from_local * normal))
    }
}

/// The pixel rectangle around a box's projected corners (the whole image when a corner is
/// behind the camera), one pixel of slack for rounding.
fn pixel_bounds(b: &OrientedBox, rotation: &UnitQuaternion<f64>, camera: &Camera) -> [usize; 4] {
    let whole = [0, 0, camera.width as usize, camera.height as usize];
    let (mut u0, mut v0, mut u1, mut v1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for corner in 0..8 {
        let sign = |bit: usize| if corner & bit == 0 { -0.5 } else { 0.5 };
        let local = Vector3::new(
            sign(1) * b.size[0],
            sign(2) * b.size[1],
            sign(4) * b.size[2],
        );
        let p = Vector3::from(b.center) + rotation * local;
        if p.z <= 1e-6 {
            return whole;
        }
        let (u, v) = (
            camera.fx * p.x / p.z + camera.cx,
            camera.fy * p.y / p.z + camera.cy,
        );
        u0 = u0.min(u);
        v0 = v0.min(v);
        u1 = u1.max(u);
        v1 = v1.max(v);
    }
    let clip = |value: f64, limit: u32| value.clamp(0.0, f64::from(limit)) as usize;
    [
        clip(u0.floor() - 1.0, camera.width),
        clip(v0.floor() - 1.0, camera.height),
        clip(u1.ceil() + 1.0, camera.width),
        clip(v1.ceil() + 1.0, camera.height),
    ]
}

fn shade(color: [f64; 3], normal: &Vector3<f64>, light: &Vector3<f64>, ambient: f64) -> [u8; 3] {
    let lambert = normal.dot(light).max(0.0);
    let k = ambient + (1.0 - ambient) * lambert;
    color.map(|c| (c * k).round().clamp(0.0, 255.0) as u8)
}

/// Renders `state` of `entities` through `camera` in the default style.
pub fn render_frame(camera: &Camera, entities: &[Entity], state: &SceneState) -> RenderedFrame {
    render_styled(camera, entities, state, &RenderStyle::default())
}

/// Renders `state` of `entities` through `camera` in `style`.
pub fn render_styled(
    camera: &Camera,
    entities: &[Entity],
    state: &SceneState,
    style: &RenderStyle,
) -> RenderedFrame {
    let mut boxes = Vec::with_capacity(entities.len() + 16);
    for (owner, (entity, placement)) in entities.iter().zip(&state.placements).enumerate() {
        // The articulated hand replaces the hand's cuboid (always the last entity).
        match &state.hand_pose {
            Some(pose) if owner + 1 == entities.len() && entity.class_name == "hand" => {
                for part in camera_parts(camera, placement, pose) {
                    boxes.push(CastBox::new(&part, entity, owner, camera));
                }
            }
            _ => boxes.push(CastBox::new(
                &camera_box(camera, entity, placement),
                entity,
                owner,
                camera,
            )),
        }
    }
    let rotation = camera.rotation();
    let to_world = rotation.inverse();
    let eye = Vector3::from(camera.eye);
    let light = rotation * Vector3::from(style.light).normalize();
    let mut noise = crate::script::SeededRandom::new(style.noise_seed);
    let table_normal = rotation * Vector3::z();
    let (width, height) = (camera.width as usize, camera.height as usize);
    let mut color = vec![0u8; width * height * 3];
    let mut depth_mm = vec![0u16; width * height];
    let mut visible_pixels = vec![0u32; entities.len()];
    for v in 0..height {
        for u in 0..width {
            let direction = Vector3::new(
                (u as f64 + 0.5 - camera.cx) / camera.fx,
                (v as f64 + 0.5 - camera.cy) / camera.fy,
                1.0,
            );
            let mut best: Option<(f64, [u8; 3], Option<usize>)> = None;
            for b in &boxes {
                let [u0, v0, u1, v1] = b.pixels;
                if u < u0 || u > u1 || v < v0 || v > v1 {
                    continue;
                }
                if let Some((t, normal)) = b.hit(&direction)
                    && best.is_none_or(|(bt, _, _)| t < bt)
                {
                    best = Some((
                        t,
                        shade(b.color, &normal, &light, style.ambient),
                        Some(b.owner),
                    ));
                }
            }
            // The table top (world z = 0): depth along the ray equals camera z since the
            // ray's camera-frame z component is 1.
            let world_direction = to_world * direction;
            if world_direction.z < -1e-9 {
                let t = -eye.z / world_direction.z;
                let hit = eye + world_direction * t;
                let inside =
                    hit.x.abs() <= TABLE_HALF[0] && (hit.y - TABLE_CENTRE_Y).abs() <= TABLE_HALF[1];
                if inside && best.is_none_or(|(bt, _, _)| t < bt) {
                    // Faint wood grain so the table is not one flat colour.
                    let grain =
                        1.0 + style.table_grain * (hit.y * 90.0 + (hit.x * 7.0).sin()).sin();
                    let c = style.table_color.map(|c| c * grain);
                    best = Some((t, shade(c, &table_normal, &light, style.ambient), None));
                }
            }
            let pixel = v * width + u;
            match best {
                Some((t, mut rgb, owner)) if t <= MAX_DEPTH_M => {
                    if style.pixel_noise > 0.0 {
                        for c in &mut rgb {
                            let v = f64::from(*c) + style.pixel_noise * noise.normal();
                            *c = v.round().clamp(0.0, 255.0) as u8;
                        }
                    }
                    color[pixel * 3..pixel * 3 + 3].copy_from_slice(&rgb);
                    depth_mm[pixel] = (t * 1000.0).round().min(f64::from(u16::MAX)) as u16;
                    if let Some(i) = owner {
                        visible_pixels[i] += 1;
                    }
                }
                _ => color[pixel * 3..pixel * 3 + 3].copy_from_slice(&style.background),
            }
        }
    }
    RenderedFrame {
        width: camera.width,
        height: camera.height,
        color,
        depth_mm,
        visible_pixels,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Placement;

    #[test]
    fn depth_is_the_exact_distance_along_the_optical_axis() {
        // A camera straight above a box: the centre pixel sees the box top.
        let camera = Camera {
            width: 64,
            height: 48,
            fx: 60.0,
            fy: 60.0,
            cx: 32.0,
            cy: 24.0,
            eye: [0.0, -0.0001, 0.5],
            target: [0.0, 0.0, 0.0],
        };
        let entity = Entity {
            instance_id: "box_0".into(),
            class_name: "box".into(),
            size: [0.1, 0.1, 0.1],
            color: [200, 0, 0],
        };
        let state = SceneState {
            placements: vec![Placement {
                position: [0.0, 0.0, 0.05],
                yaw: 0.3,
            }],
            hand_pose: None,
        };
        let frame = render_frame(&camera, &[entity], &state);
        let centre = 24 * 64 + 32;
        // Top face at z = 0.1 seen from 0.5: 400 mm.
        assert_eq!(frame.depth_mm[centre], 400);
        assert!(frame.color[centre * 3] > 100 && frame.color[centre * 3 + 1] == 0);
        // The table around the box: 500 mm.
        assert_eq!(frame.depth_mm[2 * 64 + 2] / 10, 50);
        assert!(frame.visible_pixels[0] > 50);
    }

    #[test]
    fn the_articulated_hand_draws_fingers_inside_its_cuboid() {
        let camera = Camera::default_for(320, 240);
        let hand = Entity {
            instance_id: "hand_0".into(),
            class_name: "hand".into(),
            size: crate::script::HAND_SIZE,
            color: [224, 172, 140],
        };
        let placement = Placement {
            position: [0.0, 0.05, 0.1],
            yaw: 0.4,
        };
        let cuboid = SceneState {
            placements: vec![placement],
            hand_pose: None,
        };
        let articulated = SceneState {
            hand_pose: Some(crate::hand_model::HandPose::RELAXED),
            ..cuboid.clone()
        };
        let solid = render_frame(&camera, std::slice::from_ref(&hand), &cuboid);
        let fingers = render_frame(&camera, std::slice::from_ref(&hand), &articulated);
        // Fewer hand pixels (gaps between the fingers, shorter fingertips) but most of them.
        let (a, b) = (fingers.visible_pixels[0], solid.visible_pixels[0]);
        assert!(a < b && a * 2 > b, "articulated {a} vs cuboid {b}");
        // The table shows through between the fingers: some pixels of the cuboid's
        // silhouette read the table's depth in the articulated frame.
        let through = solid
            .depth_mm
            .iter()
            .zip(&fingers.depth_mm)
            .filter(|(s, f)| **f > **s + 50)
            .count();
        assert!(through > 0);
    }
}
