//! The pinhole (or thin-lens) camera, set up as rayshade's viewing.c does.

use super::CameraError;
use super::settings::{RenderSettings, Stereo};
use crate::math::{Ray, Vec3, deg2rad};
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
    pub fn new(spec: &CameraSpec, s: &RenderSettings) -> Result<Camera, CameraError> {
        let mut pos = spec.eyep;
        // Yields the unnormalized eye-to-look-point vector rather than the
        // unit direction: rayshade (RSViewing) starts `firstray` from that
        // exact difference, not from the unit vector scaled back by
        // `lookdist`, and the last bits of every eye ray depend on it.
        let basis = |pos: Vec3| -> Result<(Vec3, f64, Vec3, Vec3), CameraError> {
            let look = spec.lookp - pos;
            let mut dir = look;
            let lookdist = dir.normalize();
            if lookdist == 0.0 {
                return Err(CameraError::EyeAtLookPoint);
            }
            let mut i = dir.cross(spec.up);
            if i.normalize() == 0.0 {
                return Err(CameraError::UpAlongView);
            }
            let j = i.cross(dir).normalized();
            Ok((look, lookdist, i, j))
        };
        let (mut look, mut lookdist, mut scrni, mut scrnj) = basis(pos)?;
        if let Some(side) = s.stereo {
            let sep = s.eyesep.ok_or(CameraError::NoEyeSeparation)?;
            let m = if side == Stereo::Left {
                -0.5 * sep
            } else {
                0.5 * sep
            };
            pos += scrni * m;
            (look, lookdist, scrni, scrnj) = basis(pos)?;
        }
        let xres = s.xres as f64;
        let yres = s.yres as f64;
        let vfov = spec.vfov.unwrap_or(spec.hfov * yres / xres);
        let mx = 2.0 * lookdist * deg2rad(0.5 * spec.hfov).tan() / xres;
        let my = -(2.0 * lookdist * deg2rad(0.5 * vfov).tan() / yres);
        let scrnx = scrni * mx;
        let scrny = scrnj * my;
        // RSViewing subtracts the two half-screen offsets as one sum.
        let firstray = look - (scrny * (0.5 * yres) + scrnx * (0.5 * xres));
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
    use crate::geom::plane::Plane;
    use crate::math::{EPSILON, FAR_AWAY, vec3};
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
        assert!(matches!(
            Camera::new(&CameraSpec::default(), &s),
            Err(CameraError::NoEyeSeparation)
        ));
    }

    #[test]
    fn a_camera_without_a_view_is_refused() {
        let s = settings(Overrides::default());
        let at_look = CameraSpec {
            eyep: vec3(1.0, 2.0, 3.0),
            lookp: vec3(1.0, 2.0, 3.0),
            ..Default::default()
        };
        let e = Camera::new(&at_look, &s).unwrap_err();
        assert!(matches!(e, CameraError::EyeAtLookPoint), "{e:?}");
        let up_along_view = CameraSpec {
            up: vec3(0.0, 2.0, 0.0),
            ..Default::default()
        };
        let e = Camera::new(&up_along_view, &s).unwrap_err();
        assert!(matches!(e, CameraError::UpAlongView), "{e:?}");
        assert_eq!(e.to_string(), "the view and up directions are identical");
    }

    #[test]
    fn eye_rays_round_as_rayshade_does() {
        // The camera of raynotes/4-surfac_body at -R 200 200. Directions and
        // plane hit points printed (as bit patterns) by the C rayshade 4.0
        // for the sample positions given; the hit points decide the checker
        // square on the plane z = 0 by the sign of z, which is 0 or one
        // rounding error (2^-51) above it.
        let spec = CameraSpec {
            eyep: vec3(8.0, -5.0, 4.0),
            lookp: vec3(3.0, 2.0, 0.3),
            ..Default::default()
        };
        let s = settings(Overrides {
            resolution: Some((200, 200)),
            ..Default::default()
        });
        let cam = Camera::new(&spec, &s).unwrap();
        let plane = Plane::new(Vec3::ZERO, vec3(0.0, 0.0, 1.0)).unwrap();
        let cases: [(f64, f64, [u64; 3], [u64; 3]); 3] = [
            (
                7.5,
                -0.5,
                [0xbfea379ef2203b44, 0x3fe25841072ad5c4, 0xbf86a60ba8cf5bbb],
                [0xc072056403e4afe8, 0x40694b4a353cfbe9, 0x3cc0000000000000],
            ),
            (
                132.5,
                71.5,
                [0xbfdc71bdb01941c6, 0x3feb34d9cf796837, 0xbfd20f52b7510b53],
                [0x3ffb332cc91ad2cc, 0x401c34eb5ee57294, 0x3cc0000000000000],
            ),
            (
                99.5,
                99.5,
                [0xbfe127becccc056e, 0x3fe7e740faff8e43, 0xbfd92a6998ff684d],
                [0x40045f25bf0c5064, 0x4004ca28fdb5f78c, 0x0000000000000000],
            ),
        ];
        for (x, y, dir, hit) in cases {
            let r = cam.ray(x, y, 0.0, 0.0, (0.0, 0.0));
            assert_eq!(
                [r.dir.x, r.dir.y, r.dir.z].map(f64::to_bits),
                dir,
                "dir at ({x}, {y})"
            );
            let t = plane.intersect(&r, EPSILON, FAR_AWAY).unwrap();
            let p = r.at(t);
            assert_eq!([p.x, p.y, p.z].map(f64::to_bits), hit, "hit at ({x}, {y})");
        }
    }
}
