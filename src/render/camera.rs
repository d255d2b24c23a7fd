//! The pinhole (or thin-lens) camera, set up as rayshade's viewing.c does.

use super::settings::{RenderSettings, Stereo};
use crate::math::{Ray, Vec3};
use crate::scene::CameraSpec;

#[derive(Clone, Debug)]
pub struct Camera {
    pub pos: Vec3,
    /// Direction toward the top-left corner of the screen.
    firstray: Vec3,
    /// One pixel to the right, one pixel down (rayshade's generic image
    /// order: the first line is the top).
    scrnx: Vec3,
    scrny: Vec3,
    /// Unit right and up vectors of the screen.
    scrni: Vec3,
    scrnj: Vec3,
    aperture: f64,
    focaldist: f64,
}

impl Camera {
    pub fn new(spec: &CameraSpec, s: &RenderSettings) -> Result<Camera, String> {
        let mut pos = spec.eyep;
        let basis = |pos: Vec3| -> Result<(Vec3, f64, Vec3, Vec3), String> {
            let mut dir = spec.lookp - pos;
            let lookdist = dir.normalize();
            if lookdist == 0.0 {
                return Err("the eye point and the look point are the same".into());
            }
            let mut i = dir.cross(spec.up);
            if i.normalize() == 0.0 {
                return Err("the view and up directions are identical".into());
            }
            let j = i.cross(dir).normalized();
            Ok((dir, lookdist, i, j))
        };
        let (mut dir, mut lookdist, mut scrni, mut scrnj) = basis(pos)?;
        if let Some(side) = s.stereo {
            let sep = s
                .eyesep
                .ok_or("no eye separation given for stereo rendering (use `eyesep` or -E)")?;
            let m = if side == Stereo::Left {
                -0.5 * sep
            } else {
                0.5 * sep
            };
            pos += scrni * m;
            (dir, lookdist, scrni, scrnj) = basis(pos)?;
        }
        let xres = s.xres as f64;
        let yres = s.yres as f64;
        let vfov = spec.vfov.unwrap_or(spec.hfov * yres / xres);
        let mx = 2.0 * lookdist * (0.5 * spec.hfov).to_radians().tan() / xres;
        let my = -(2.0 * lookdist * (0.5 * vfov).to_radians().tan() / yres);
        let scrnx = scrni * mx;
        let scrny = scrnj * my;
        let firstray = dir * lookdist - scrny * (0.5 * yres) - scrnx * (0.5 * xres);
        Ok(Camera {
            pos,
            firstray,
            scrnx,
            scrny,
            scrni,
            scrnj,
            aperture: spec.aperture,
            focaldist: spec.focaldist.unwrap_or(lookdist),
        })
    }

    pub fn has_aperture(&self) -> bool {
        self.aperture > 0.0
    }

    /// The eye ray through screen position (x, y) in pixels. `lens` is a
    /// point of the unit square [-1, 1]^2 (used only with an aperture).
    pub fn ray(&self, x: f64, y: f64, time: f64, frame: f64, lens: (f64, f64)) -> Ray {
        let dir = (self.firstray + self.scrnx * x + self.scrny * y).normalized();
        let base = Ray {
            frame,
            ..Ray::new(self.pos, dir, time)
        };
        if self.aperture <= 0.0 {
            return base;
        }
        // Offset the origin on the lens and aim at the point of the ray at
        // the focal distance, which stays sharp.
        let inc = self.scrni * (self.aperture * lens.0) + self.scrnj * (self.aperture * lens.1);
        let d = (dir * self.focaldist - inc).normalized();
        base.spawn(self.pos + inc, d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::settings::Overrides;
    use crate::scene::FileSettings;

    fn settings(cli: Overrides) -> RenderSettings {
        RenderSettings::resolve(&FileSettings::default(), &cli).unwrap()
    }

    #[test]
    fn centre_ray_looks_at_look_point_and_top_is_up() {
        let s = settings(Overrides {
            resolution: Some((100, 100)),
            ..Default::default()
        });
        let cam = Camera::new(&CameraSpec::default(), &s).unwrap();
        let r = cam.ray(50.0, 50.0, 0.0, 0.0, (0.0, 0.0));
        assert!((r.dir - crate::math::vec3(0.0, 1.0, 0.0)).length() < 1e-12);
        // Line 0 is the top of the picture: +z with the default up vector.
        assert!(cam.ray(50.0, 0.0, 0.0, 0.0, (0.0, 0.0)).dir.z > 0.0);
        assert!(cam.ray(0.0, 50.0, 0.0, 0.0, (0.0, 0.0)).dir.x < 0.0);
    }

    #[test]
    fn stereo_moves_eye_by_half_separation_along_right() {
        let s = settings(Overrides {
            stereo: Some(Stereo::Left),
            eyesep: Some(2.0),
            ..Default::default()
        });
        let cam = Camera::new(&CameraSpec::default(), &s).unwrap();
        assert!((cam.pos - crate::math::vec3(-1.0, -10.0, 0.0)).length() < 1e-12);
        let s = settings(Overrides {
            stereo: Some(Stereo::Right),
            ..Default::default()
        });
        assert!(Camera::new(&CameraSpec::default(), &s).is_err());
    }
}
