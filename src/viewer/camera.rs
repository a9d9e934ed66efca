//! The page's orbit camera: yaw and pitch about a target (the model's centre plus a pan offset), at a distance in
//! model radii; matrices in wgpu's conventions (right-handed, depth in [0, 1], column-major, f32 as the GPU takes).

use glam::{DVec3, Mat4, Vec3, Vec4};

/// Vertical field of view, radians.
pub const FIELD_OF_VIEW: f32 = 0.7;
/// Pitch is kept inside ±this (radians), short of the poles where the view's up vector degenerates.
pub const MAX_PITCH: f32 = 1.5;
/// Camera distance range, in model radii.
pub const DISTANCE_RANGE: (f32, f32) = (0.3, 20.0);

/// An orbit camera around a model of centre `center` and radius `radius`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    /// Radians about +y.
    pub yaw: f32,
    /// Radians above the xz plane.
    pub pitch: f32,
    /// Eye to target, in model radii.
    pub distance: f32,
    /// The target's offset from the model centre (world units).
    pub target_offset: Vec3,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera { yaw: 0.7, pitch: 0.45, distance: 2.6, target_offset: Vec3::ZERO }
    }
}

/// The pixel viewport and the model the camera frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viewport {
    pub width: u32,
    pub height: u32,
    pub center: Vec3,
    pub radius: f32,
}

/// The vertical field of view (radians) of a viewport: [`FIELD_OF_VIEW`], or in a portrait view (a phone) what keeps
/// that field of view across its width, so the model fits it.
fn vertical_field_of_view(vp: &Viewport) -> f32 {
    let aspect = vp.width.max(1) as f32 / vp.height.max(1) as f32;
    if aspect < 1.0 {
        2.0 * libm::atanf(libm::tanf(0.5 * FIELD_OF_VIEW) / aspect)
    } else {
        FIELD_OF_VIEW
    }
}

impl OrbitCamera {
    /// From the target towards the eye (unit).
    pub fn view_direction(&self) -> Vec3 {
        Vec3::new(self.pitch.cos() * self.yaw.cos(), self.pitch.sin(), self.pitch.cos() * self.yaw.sin())
    }

    /// `clip_from_world`.
    pub fn view_proj(&self, vp: &Viewport) -> Mat4 {
        let target = vp.center + self.target_offset;
        let eye = target + self.view_direction() * vp.radius * self.distance;
        let aspect = vp.width.max(1) as f32 / vp.height.max(1) as f32;
        let proj = perspective(vertical_field_of_view(vp), aspect, vp.radius * 0.02, vp.radius * 40.0);
        proj * look_at(eye, target, Vec3::Y)
    }

    /// The light direction: from the camera, tilted up.
    pub fn light(&self) -> Vec3 {
        (self.view_direction() + Vec3::new(0.3, 0.6, 0.2)).normalize()
    }

    /// The world-space segment under pixel `(x, y)` from the near to the far plane.
    pub fn pixel_ray(&self, vp: &Viewport, x: f64, y: f64) -> (DVec3, DVec3) {
        let inverse = self.view_proj(vp).inverse().as_dmat4();
        let ndc_x = 2.0 * x / vp.width.max(1) as f64 - 1.0;
        let ndc_y = 1.0 - 2.0 * y / vp.height.max(1) as f64;
        let unproject = |z: f64| {
            let p = inverse * glam::DVec4::new(ndc_x, ndc_y, z, 1.0);
            p.truncate() / p.w
        };
        (unproject(0.0), unproject(1.0))
    }

    /// Rotates by a drag of `(dx, dy)` pixels (non-finite input ignored).
    pub fn orbit(&mut self, dx: f64, dy: f64) {
        if dx.is_finite() && dy.is_finite() {
            self.yaw += dx as f32 * 0.01;
            self.pitch = (self.pitch + dy as f32 * 0.01).clamp(-MAX_PITCH, MAX_PITCH);
        }
    }

    /// Moves the target by a drag of `(dx, dy)` pixels in the view plane, so that the point under the cursor at
    /// the target's depth follows it.
    pub fn pan(&mut self, vp: &Viewport, dx: f64, dy: f64) {
        if !(dx.is_finite() && dy.is_finite()) {
            return;
        }
        let dir = self.view_direction();
        let right = dir.cross(Vec3::Y).normalize_or_zero();
        let up = right.cross(dir).normalize_or_zero();
        let scale =
            2.0 * vp.radius * self.distance * libm::tanf(0.5 * vertical_field_of_view(vp)) / vp.height.max(1) as f32;
        self.target_offset += (right * dx as f32 - up * dy as f32) * scale;
    }

    /// Multiplies the distance by `factor` (clamped; non-positive or non-finite factors ignored).
    pub fn zoom(&mut self, factor: f64) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance * factor as f32).clamp(DISTANCE_RANGE.0, DISTANCE_RANGE.1);
        }
    }

    /// Sets yaw, pitch and distance (clamped; non-finite values leave that one unchanged).
    pub fn set(&mut self, yaw: f64, pitch: f64, distance: f64) {
        if yaw.is_finite() {
            self.yaw = yaw as f32;
        }
        if pitch.is_finite() {
            self.pitch = (pitch as f32).clamp(-MAX_PITCH, MAX_PITCH);
        }
        if distance.is_finite() {
            self.distance = (distance as f32).clamp(DISTANCE_RANGE.0, DISTANCE_RANGE.1);
        }
    }
}

/// A right-handed perspective projection to wgpu's depth range [0, 1] (column-major), `fov_y` in radians.
pub fn perspective(fov_y: f32, aspect: f32, near: f32, far: f32) -> Mat4 {
    let f = 1.0 / (0.5 * fov_y).tan();
    Mat4::from_cols(
        Vec4::new(f / aspect, 0.0, 0.0, 0.0),
        Vec4::new(0.0, f, 0.0, 0.0),
        Vec4::new(0.0, 0.0, far / (near - far), -1.0),
        Vec4::new(0.0, 0.0, near * far / (near - far), 0.0),
    )
}

/// A right-handed view matrix looking from `eye` at `target` (`view_from_world`).
pub fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Mat4 {
    let f = (target - eye).normalize();
    let s = f.cross(up).normalize();
    let u = s.cross(f);
    Mat4::from_cols(
        Vec4::new(s.x, u.x, -f.x, 0.0),
        Vec4::new(s.y, u.y, -f.y, 0.0),
        Vec4::new(s.z, u.z, -f.z, 0.0),
        Vec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn viewport() -> Viewport {
        Viewport { width: 800, height: 500, center: Vec3::new(1.0, -2.0, 0.5), radius: 3.0 }
    }

    fn to_ndc(m: Mat4, p: Vec3) -> Vec3 {
        let c = m * p.extend(1.0);
        c.truncate() / c.w
    }

    #[test]
    fn the_target_is_at_the_centre_of_the_view_and_inside_the_depth_range() {
        let vp = viewport();
        for cam in [OrbitCamera::default(), OrbitCamera { yaw: -2.0, pitch: -1.2, distance: 0.5, ..Default::default() }]
        {
            let p = to_ndc(cam.view_proj(&vp), vp.center);
            assert!(p.x.abs() < 1e-5 && p.y.abs() < 1e-5, "{p:?}");
            assert!(p.z > 0.0 && p.z < 1.0, "depth {}", p.z);
            // The eye is `distance` radii away along the view direction.
            let eye = vp.center + cam.view_direction() * vp.radius * cam.distance;
            assert!(((eye - vp.center).length() - vp.radius * cam.distance).abs() < 1e-4);
        }
    }

    #[test]
    fn the_pixel_ray_through_the_centre_passes_through_the_target_and_corners_map_back() {
        let (vp, cam) = (viewport(), OrbitCamera::default());
        let (near, far) = cam.pixel_ray(&vp, 400.0, 250.0);
        let d = (far - near).normalize();
        let to_target = vp.center.as_dvec3() - near;
        assert!((to_target - d * to_target.dot(d)).length() < 1e-4 * vp.radius as f64);
        // A corner pixel's ray projects back to that corner.
        let (near, _) = cam.pixel_ray(&vp, 0.0, 0.0);
        let p = to_ndc(cam.view_proj(&vp), near.as_vec3());
        assert!((p.x + 1.0).abs() < 1e-3 && (p.y - 1.0).abs() < 1e-3, "{p:?}");
    }

    #[test]
    fn controls_clamp_and_ignore_non_finite_input() {
        let mut cam = OrbitCamera::default();
        cam.orbit(0.0, 1e6);
        assert_eq!(cam.pitch, MAX_PITCH);
        cam.orbit(f64::NAN, 1.0);
        assert_eq!(cam.pitch, MAX_PITCH);
        cam.zoom(1e9);
        assert_eq!(cam.distance, DISTANCE_RANGE.1);
        cam.zoom(-1.0);
        assert_eq!(cam.distance, DISTANCE_RANGE.1);
        cam.set(f64::INFINITY, -9.0, 0.0);
        assert_eq!((cam.yaw, cam.pitch, cam.distance), (OrbitCamera::default().yaw, -MAX_PITCH, DISTANCE_RANGE.0));
        // Panning right by the viewport's height moves the target by the visible height at its depth.
        let vp = viewport();
        let mut cam = OrbitCamera::default();
        cam.pan(&vp, vp.height as f64, 0.0);
        let visible = 2.0 * vp.radius * cam.distance * (0.5 * FIELD_OF_VIEW).tan();
        assert!((cam.target_offset.length() - visible).abs() < 1e-4 * visible);
        assert!(cam.target_offset.dot(cam.view_direction()).abs() < 1e-5);
    }
}
