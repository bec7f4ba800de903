//! Oriented boxes in the camera frame (OpenCV: x right, y down, z forward), their DOPE
//! cuboid corners, ray entry and pinhole projection.

use manigraph_msgs::{Pose, Vector3};

/// Pinhole intrinsics (rectified image: no distortion).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    /// Pixel of a camera-frame point (`None` behind the camera).
    pub fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        (p[2] > 1e-9).then(|| {
            [
                self.fx * p[0] / p[2] + self.cx,
                self.fy * p[1] / p[2] + self.cy,
            ]
        })
    }

    /// The camera-frame point at pixel `(u, v)` and depth `z`.
    pub fn back_project(&self, u: f64, v: f64, z: f64) -> [f64; 3] {
        [(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z]
    }
}

/// How many turns about its own z axis map a uniformly coloured cuboid of full extents
/// `size` onto itself (a quarter turn with a square x-y footprint, else a half turn): the
/// pose ambiguity the DOPE post-processing resolves and the training labels fold away.
pub fn cuboid_yaw_symmetry(size: [f64; 3]) -> usize {
    if (size[0] - size[1]).abs() < 1e-9 {
        4
    } else {
        2
    }
}

/// A box: centre, unit quaternion `[x, y, z, w]` (box axes in the camera frame) and full
/// extents along its own x, y, z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientedBox {
    pub center: [f64; 3],
    pub rotation: [f64; 4],
    pub size: [f64; 3],
}

/// `v` rotated by the unit quaternion `q = [x, y, z, w]`.
pub(crate) fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [x, y, z, w] = q;
    // v' = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    let u = [x, y, z];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let t = cross(u, v).map(|c| 2.0 * c);
    let ut = cross(u, t);
    [
        v[0] + w * t[0] + ut[0],
        v[1] + w * t[1] + ut[1],
        v[2] + w * t[2] + ut[2],
    ]
}

/// Where the ray `origin + t * direction` (box coordinates) enters the box of half extents
/// `half` centred at the origin (slab method); `None` when it misses or the box is behind.
pub(crate) fn slab_entry(origin: [f64; 3], direction: [f64; 3], half: [f64; 3]) -> Option<f64> {
    let (mut near, mut far) = (f64::NEG_INFINITY, f64::INFINITY);
    for i in 0..3 {
        if direction[i].abs() < 1e-12 {
            if origin[i].abs() > half[i] {
                return None;
            }
            continue;
        }
        let (t0, t1) = (
            (-half[i] - origin[i]) / direction[i],
            (half[i] - origin[i]) / direction[i],
        );
        near = near.max(t0.min(t1));
        far = far.min(t0.max(t1));
        if near > far {
            return None;
        }
    }
    (near > 0.0).then_some(near)
}

impl OrientedBox {
    /// From a message pose and size; `None` for non-finite values, a zero quaternion or a
    /// non-positive size.
    pub fn from_pose(pose: &Pose, size: &Vector3) -> Option<Self> {
        let p = &pose.position;
        let q = &pose.orientation;
        let values = [p.x, p.y, p.z, q.x, q.y, q.z, q.w, size.x, size.y, size.z];
        if values.iter().any(|v| !v.is_finite()) || size.x <= 0.0 || size.y <= 0.0 || size.z <= 0.0
        {
            return None;
        }
        let norm = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
        if norm < 1e-9 {
            return None;
        }
        Some(Self {
            center: [p.x, p.y, p.z],
            rotation: [q.x / norm, q.y / norm, q.z / norm, q.w / norm],
            size: [size.x, size.y, size.z],
        })
    }

    /// How far along the ray from the camera centre through `direction` the ray enters the
    /// box (in units of `direction`: with `direction.z = 1`, the camera-frame depth of the
    /// hit); `None` when it misses or the box is behind.
    pub fn ray_entry(&self, direction: [f64; 3]) -> Option<f64> {
        let [x, y, z, w] = self.rotation;
        let inverse = [-x, -y, -z, w];
        let d = rotate(inverse, direction);
        let o = rotate(inverse, self.center.map(|c| -c));
        slab_entry(o, d, self.size.map(|s| s / 2.0))
    }

    /// The 8 corners in DOPE's order (0 = +x -y +z front-top-right, 1 front-top-left,
    /// 2 front-bottom-left, 3 front-bottom-right, 4-7 the same at the rear, -z), then the
    /// centroid.
    pub fn cuboid_points(&self) -> [[f64; 3]; 9] {
        let [w, h, d] = self.size.map(|s| s / 2.0);
        let local = [
            [w, -h, d],
            [-w, -h, d],
            [-w, h, d],
            [w, h, d],
            [w, -h, -d],
            [-w, -h, -d],
            [-w, h, -d],
            [w, h, -d],
            [0.0, 0.0, 0.0],
        ];
        local.map(|l| {
            let r = rotate(self.rotation, l);
            [
                r[0] + self.center[0],
                r[1] + self.center[1],
                r[2] + self.center[2],
            ]
        })
    }
}

#[cfg(test)]
mod symmetry_tests {
    use super::cuboid_yaw_symmetry;

    #[test]
    fn square_footprints_have_four_turns_others_two() {
        assert_eq!(cuboid_yaw_symmetry([0.1, 0.1, 0.3]), 4);
        assert_eq!(cuboid_yaw_symmetry([0.1, 0.2, 0.1]), 2);
    }
}
