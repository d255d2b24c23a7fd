//! Shading: the colour of a ray, computed as rayshade's shade.c,
//! surfshade.c and shadow.c compute it.
//!
//! Order of operations for a hit (kept exactly, since the pictures depend on
//! it): ambient times the ambient light; for each light, Lambert diffuse and
//! Phong specular if the light reaches the point (or translucent light from
//! behind); then, below the depth limit, the refracted ray (weighted by
//! transparency times body colour) and the reflected ray (specular colour
//! times reflectivity, plus the transmitted weight on total internal
//! reflection), each only if its weight times the ray's contribution is
//! above the cutoff. Atmospheric effects apply to rays outside every object.

pub mod cache;
mod surfprops;

use crate::light::{Light, LightKind};
use crate::math::coord_sys;
use crate::math::{Color, EPSILON, FAR_AWAY, Ray, Vec3};
use crate::model::surface::Surface;
use crate::object::{
    HitList, TraceStats, intersect, intersect_noting_first, occluded, occluded_any_order,
};
use crate::random::Drand48;
use crate::scene::Scene;
use crate::texture::SampleIndex;
pub use cache::{Occluder, ShadowCache};
pub use surfprops::{SurfPoint, compute_surf_props, shading_surface};

/// Rayshade's SHADOW_EPSILON: shadow rays ignore hits closer than this.
const SHADOW_EPSILON: f64 = 4.0 * EPSILON;

/// A light and where its shadow-cache slot is.
#[derive(Clone, Copy)]
struct LightRef<'s> {
    light: &'s Light,
    index: usize,
    depth: i32,
}

/// Shading options resolved from the command line, the file and defaults.
#[derive(Clone, Debug)]
pub struct ShadeOptions {
    pub maxdepth: i32,
    pub cutoff: Color,
    pub no_shadows: bool,
    /// Transparent objects let attenuated light through to shadows.
    pub shadowtransp: bool,
    /// Samples per side of a pixel (for extended lights and apertures).
    pub sidesamples: i32,
}

/// Counters for the statistics report, one set per thread.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShadeStats {
    pub eye_rays: u64,
    pub shadow_rays: u64,
    pub shadow_hits: u64,
    pub reflect_rays: u64,
    pub refract_rays: u64,
    pub hit_rays: u64,
    pub cache_hits: u64,
    pub cache_misses: u64,
    pub trace: TraceStats,
}

impl ShadeStats {
    pub fn add(&mut self, o: &ShadeStats) {
        self.eye_rays += o.eye_rays;
        self.shadow_rays += o.shadow_rays;
        self.shadow_hits += o.shadow_hits;
        self.reflect_rays += o.reflect_rays;
        self.refract_rays += o.refract_rays;
        self.hit_rays += o.hit_rays;
        self.cache_hits += o.cache_hits;
        self.cache_misses += o.cache_misses;
        self.trace.add(&o.trace);
    }
}

/// A medium a ray travels through, linked to the one it was entered from.
#[derive(Clone, Copy, Debug)]
pub struct Medium<'m> {
    pub index: f64,
    pub statten: f64,
    pub next: Option<&'m Medium<'m>>,
}

/// Per-ray state that rayshade keeps in its `Ray` struct.
#[derive(Clone, Copy, Debug)]
pub struct RayInfo<'m> {
    pub depth: i32,
    /// The eye-ray sample number (extended lights and apertures use it).
    pub sample: i32,
    pub media: Option<&'m Medium<'m>>,
}

/// Everything shading needs: the scene and the resolved options, plus the
/// thread's random stream and counters.
pub struct Shader<'s> {
    pub scene: &'s Scene,
    pub opts: &'s ShadeOptions,
}

pub struct ShadeCtx<'c, 's> {
    pub rng: &'c mut Drand48,
    pub stats: &'c mut ShadeStats,
    pub cache: &'c mut ShadowCache<'s>,
}

impl<'s> Shader<'s> {
    fn sample_index(&self, sample: i32) -> SampleIndex {
        SampleIndex {
            sample,
            sidesamples: self.opts.sidesamples,
        }
    }

    /// Distance to the nearest hit of `ray` in the world beyond `mindist`,
    /// with its path in `hits` (filled in place: a hit list is large, and
    /// every ray makes one).
    pub fn trace(
        &self,
        ray: &Ray,
        mindist: f64,
        maxdist: f64,
        stats: &mut ShadeStats,
        hits: &mut HitList<'s>,
    ) -> Option<f64> {
        let mut dist = maxdist;
        intersect(
            &self.scene.world,
            ray,
            hits,
            mindist,
            &mut dist,
            &mut stats.trace,
        )
        .then_some(dist)
    }

    /// The colour seen along `ray` (rayshade's TraceRay + ShadeRay), with
    /// whether anything was hit (for the alpha channel).
    pub fn ray_color(
        &self,
        ray: &Ray,
        info: RayInfo,
        contrib: Color,
        ctx: &mut ShadeCtx<'_, 's>,
    ) -> (Color, bool) {
        let mut hits = HitList::new();
        let hit = self.trace(ray, EPSILON, FAR_AWAY, ctx.stats, &mut hits);
        (
            self.shade_ray(hit, &hits, ray, info, contrib, ctx),
            hit.is_some(),
        )
    }

    /// Shades what `trace` found: `hit` is its distance, `hits` its path.
    fn shade_ray(
        &self,
        hit: Option<f64>,
        hits: &HitList<'s>,
        ray: &Ray,
        info: RayInfo,
        contrib: Color,
        ctx: &mut ShadeCtx<'_, 's>,
    ) -> Color {
        let scene = self.scene;
        let Some(dist) = hit else {
            let mut color = scene.background;
            if info.media.is_none() {
                scene.atmosphere.apply_background(ray, &mut color);
            }
            return color;
        };
        let base = shading_surface(hits);
        let mut textured = None;
        let sp = compute_surf_props(
            hits,
            ray,
            dist,
            base,
            &mut textured,
            ctx.rng,
            self.sample_index(info.sample),
        );
        let surf = textured.as_ref().unwrap_or(base);
        ctx.stats.hit_rays += 1;
        let mut color = self.shade(&sp, ray, info, surf, contrib, ctx);
        if info.media.is_none() {
            scene.atmosphere.apply(ray, sp.pos, dist, &mut color);
        }
        color
    }

    fn shade(
        &self,
        sp: &SurfPoint,
        ray: &Ray,
        info: RayInfo,
        surf: &Surface,
        contrib: Color,
        ctx: &mut ShadeCtx<'_, 's>,
    ) -> Color {
        let mut color = surf.amb * self.scene.ambient;
        let k = -ray.dir.dot(sp.norm);
        let refl = ray.dir + sp.norm * (2.0 * k);
        for (index, light) in self.scene.lights.iter().enumerate() {
            let which = LightRef {
                light,
                index,
                depth: info.depth,
            };
            self.light_ray(which, sp, &refl, surf, ray, info.sample, &mut color, ctx);
        }
        if info.depth >= self.opts.maxdepth {
            return color;
        }
        let cutoff = self.opts.cutoff;
        let above_cutoff = |c: Color| c.r > cutoff.r || c.g > cutoff.g || c.b > cutoff.b;
        let mut reflectivity = surf.spec.scale(surf.reflect);
        if surf.transp > EPSILON {
            let intens = surf.body.scale(surf.transp);
            let newcontrib = intens * contrib;
            if above_cutoff(newcontrib)
                && self.transmit(ray, sp, k, surf, info, newcontrib, intens, &mut color, ctx)
            {
                // Total internal reflection: the transmitted weight goes to
                // the reflected ray.
                reflectivity += intens;
            }
        }
        if reflectivity.r > EPSILON || reflectivity.g > EPSILON || reflectivity.b > EPSILON {
            let newcontrib = reflectivity * contrib;
            if above_cutoff(newcontrib) {
                ctx.stats.reflect_rays += 1;
                let newray = ray.spawn(sp.pos, refl);
                let newinfo = RayInfo {
                    depth: info.depth + 1,
                    ..info
                };
                let mut hits = HitList::new();
                let hit = self.trace(&newray, EPSILON, FAR_AWAY, ctx.stats, &mut hits);
                let c = self.shade_ray(hit, &hits, &newray, newinfo, newcontrib, ctx);
                color += c * reflectivity;
            }
        }
        color
    }

    #[allow(clippy::too_many_arguments)]
    fn light_ray(
        &self,
        which: LightRef,
        sp: &SurfPoint,
        refl: &Vec3,
        surf: &Surface,
        eye: &Ray,
        sample: i32,
        color: &mut Color,
        ctx: &mut ShadeCtx<'_, 's>,
    ) {
        let light = which.light;
        let ld = light.direction(sp.pos, ctx.rng);
        let mut costheta = ld.dir.dot(sp.norm);
        if sp.smooth {
            // Trust the geometric normal when only the shading normal says
            // the light is behind.
            let cosalpha = ld.dir.dot(sp.gnorm);
            if costheta <= 0.0 && cosalpha > 0.0 {
                costheta = cosalpha;
            }
        }
        let ray = eye.spawn(sp.pos, ld.dir);
        if costheta <= 0.0 {
            if surf.translucency < EPSILON {
                return;
            }
            let Some(lcolor) = self.light_intens(which, &ray, ld.dist, surf.noshadow, sample, ctx)
            else {
                return;
            };
            let cosalpha = -refl.dot(ld.dir);
            lighting(
                -costheta,
                cosalpha,
                lcolor,
                surf.translu,
                surf.body,
                surf.stexp,
                color,
            );
            // Rayshade scales the whole colour so far, not just this term.
            *color = color.scale(surf.translucency);
        } else {
            let Some(lcolor) = self.light_intens(which, &ray, ld.dist, surf.noshadow, sample, ctx)
            else {
                return;
            };
            let cosalpha = refl.dot(ld.dir);
            lighting(
                costheta, cosalpha, lcolor, surf.diff, surf.spec, surf.srexp, color,
            );
        }
    }

    /// Light arriving at `ray.pos` from `light`, or `None` in shadow.
    fn light_intens(
        &self,
        which: LightRef,
        ray: &Ray,
        dist: f64,
        noshadow: bool,
        sample: i32,
        ctx: &mut ShadeCtx<'_, 's>,
    ) -> Option<Color> {
        let light = which.light;
        let noshadow = noshadow || !light.shadow;
        match &light.kind {
            LightKind::Spot { .. } => {
                let atten = light.spot_attenuation(ray.dir);
                if atten == 0.0 {
                    return None;
                }
                self.shadowed(which, light.color, ray, dist, noshadow, sample, ctx)
                    .map(|c| c.scale(atten))
            }
            LightKind::Extended { pos, radius } => {
                if noshadow {
                    return Some(light.color);
                }
                // One jittered point of the sphere's disc, chosen by the
                // eye ray's sample number.
                let ldir = *pos - ray.pos;
                let (u_axis, v_axis) = coord_sys(ldir);
                let side = self.opts.sidesamples.max(1);
                let jit = 2.0 * radius / side as f64;
                let mut vpos = -radius + (sample % side) as f64 * jit;
                let mut upos = -radius + (sample / side) as f64 * jit;
                vpos += ctx.rng.next_f64() * jit;
                upos += ctx.rng.next_f64() * jit;
                let mut dir = u_axis * upos + v_axis * vpos + ldir;
                let ldist = dir.normalize();
                let r = ray.spawn(ray.pos, dir);
                self.shadowed(which, light.color, &r, ldist, noshadow, sample, ctx)
            }
            _ => self.shadowed(which, light.color, ray, dist, noshadow, sample, ctx),
        }
    }

    /// Rayshade's `Shadowed`: the light's colour as it reaches the point
    /// through transparent objects, or `None` when something opaque blocks it.
    #[allow(clippy::too_many_arguments)]
    fn shadowed(
        &self,
        which: LightRef,
        color: Color,
        ray: &Ray,
        dist: f64,
        noshadow: bool,
        sample: i32,
        ctx: &mut ShadeCtx<'_, 's>,
    ) -> Option<Color> {
        if noshadow || self.opts.no_shadows {
            return Some(color);
        }
        ctx.stats.shadow_rays += 1;
        if let Some(occ) = ctx.cache.get(which.index, which.depth) {
            if occ.blocks(ray, SHADOW_EPSILON, dist, &mut ctx.stats.trace) {
                ctx.stats.cache_hits += 1;
                ctx.stats.shadow_hits += 1;
                return None;
            }
            ctx.stats.cache_misses += 1;
            ctx.cache.set(which.index, which.depth, None);
        }
        if self.opts.shadowtransp && !self.scene.all_opaque {
            return self.shadowed_through(which, color, ray, dist, sample, ctx);
        }
        // Any hit settles the ray: with nothing on the way the light arrives
        // whole, and whatever lies in front of an opaque object, the light
        // does not get past it.
        let mut first = HitList::new();
        let find = if self.scene.untransformed {
            // Which occluder is found first then changes nothing: not the
            // answer for a later ray R of this light and depth, tested
            // against the cached occluder O first, which is "O blocks R,
            // or the walk finds something on R". Without
            // transformations, O's cached test is O's own test on R with
            // the distances the walk would give it, so when O blocks R,
            // the walk reaches O (the hierarchy's padded boxes enclose what
            // their items' tests hit, which is what lets it give the hits
            // a plain list gives) and finds something too: the answer is
            // the walk's, whatever O is. `tests/shadow_walks.rs` renders
            // scenes both ways.
            occluded_any_order
        } else {
            occluded
        };
        if !find(
            &self.scene.world,
            ray,
            &mut first,
            SHADOW_EPSILON,
            dist,
            &mut ctx.stats.trace,
        ) {
            return Some(color);
        }
        ctx.stats.shadow_hits += 1;
        ctx.cache
            .set(which.index, which.depth, Occluder::from_hits(&first));
        None
    }

    /// `shadowed` when objects may let light through: the first hit
    /// `occluded` finds (nearest boxes first) decides whether the light is
    /// blocked there (an opaque object) or the hits are walked in order
    /// (one that lets light through), as they are in rayshade from the
    /// nearest on. The nearest-hit walk finds that first hit on its way
    /// (`intersect_noting_first`), so one walk gives both.
    fn shadowed_through(
        &self,
        which: LightRef,
        color: Color,
        ray: &Ray,
        dist: f64,
        sample: i32,
        ctx: &mut ShadeCtx<'_, 's>,
    ) -> Option<Color> {
        let mut hits = HitList::new();
        let mut first = HitList::new();
        let mut s = dist;
        if !intersect_noting_first(
            &self.scene.world,
            ray,
            &mut hits,
            &mut first,
            SHADOW_EPSILON,
            &mut s,
            &mut ctx.stats.trace,
        ) {
            return Some(color);
        }
        ctx.stats.shadow_hits += 1;
        let lets_light_through = shading_surface(&first).transp >= EPSILON;
        if !lets_light_through {
            ctx.cache
                .set(which.index, which.depth, Occluder::from_hits(&first));
            return None;
        }
        let mut totaldist = 0.0;
        let mut prev_statten: Option<f64> = None;
        let mut res = color;
        loop {
            let base = shading_surface(&hits);
            if base.transp < EPSILON {
                ctx.cache
                    .set(which.index, which.depth, Occluder::from_hits(&hits));
                return None;
            }
            // Attenuation inside the object the ray has just crossed.
            if let Some(statten) = prev_statten
                && statten != 1.0
            {
                res = res.scale(statten.powf(s - totaldist));
            }
            let mut textured = None;
            let sp = compute_surf_props(
                &hits,
                ray,
                s,
                base,
                &mut textured,
                ctx.rng,
                self.sample_index(sample),
            );
            let surf = textured.as_ref().unwrap_or(base);
            prev_statten = sp.entering.then_some(surf.statten);
            res = res.scale(surf.transp) * surf.body;
            if res.r < EPSILON && res.g < EPSILON && res.b < EPSILON {
                return None;
            }
            totaldist = s + EPSILON;
            match self.trace(ray, totaldist, dist, ctx.stats, &mut hits) {
                Some(d) => s = d,
                None => return Some(res),
            }
        }
    }

    /// Refracted ray; returns true on total internal reflection.
    #[allow(clippy::too_many_arguments)]
    fn transmit(
        &self,
        ray: &Ray,
        sp: &SurfPoint,
        k: f64,
        surf: &Surface,
        info: RayInfo,
        contrib: Color,
        intens: Color,
        color: &mut Color,
        ctx: &mut ShadeCtx<'_, 's>,
    ) -> bool {
        let top_index = self.scene.atmosphere.index;
        let pushed;
        let (dir, media) = if sp.entering {
            let from = info.media.map_or(top_index, |m| m.index);
            let Some(dir) = refract(from, surf.index, ray.dir, sp.norm, k) else {
                return true;
            };
            pushed = Medium {
                index: surf.index,
                statten: surf.statten,
                next: info.media,
            };
            (dir, Some(&pushed))
        } else {
            let outer = info.media.and_then(|m| m.next);
            let to = outer.map_or(top_index, |m| m.index);
            let Some(dir) = refract(surf.index, to, ray.dir, sp.norm, k) else {
                return true;
            };
            (dir, outer)
        };
        ctx.stats.refract_rays += 1;
        let newray = ray.spawn(sp.pos, dir);
        let newinfo = RayInfo {
            depth: info.depth + 1,
            sample: info.sample,
            media,
        };
        let mut hits = HitList::new();
        let hit = self.trace(&newray, EPSILON, FAR_AWAY, ctx.stats, &mut hits);
        let dist = hit.unwrap_or(FAR_AWAY);
        let mut c = self.shade_ray(hit, &hits, &newray, newinfo, contrib, ctx) * intens;
        // The medium the ray travelled through absorbs along its length,
        // also when it hit nothing.
        let statten = media.map_or(1.0, |m| m.statten);
        if statten != 1.0 {
            c = c.scale(statten.powf(dist));
        }
        *color += c;
        false
    }
}

/// Diffuse and specular terms for one light (rayshade's `Lighting`).
fn lighting(
    costheta: f64,
    cosalpha: f64,
    lcolor: Color,
    diff: Color,
    spec: Color,
    coef: f64,
    color: &mut Color,
) {
    *color += diff.scale(costheta) * lcolor;
    if coef < EPSILON || cosalpha <= 0.0 {
        return;
    }
    let intens = cosalpha.powf(coef);
    *color += spec.scale(intens) * lcolor;
}

/// Snell's law: the refracted direction from a medium of index `from` into
/// one of index `to`, or `None` on total internal reflection. `cos1` is
/// -I.N as computed by the shader.
fn refract(from: f64, to: f64, i: Vec3, n: Vec3, cos1: f64) -> Option<Vec3> {
    let (nrm, cos1) = if cos1 < 0.0 { (-n, -cos1) } else { (n, cos1) };
    let kn = from / to;
    let cos2 = 1.0 - kn * kn * (1.0 - cos1 * cos1);
    if cos2 < 0.0 {
        return None;
    }
    let k = kn * cos1 - cos2.sqrt();
    Some(i * kn + nrm * k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{rgb, vec3};

    #[test]
    fn lambert_and_phong_terms() {
        let mut c = Color::BLACK;
        // Light at 60 degrees from the normal: cos = 0.5.
        lighting(
            0.5,
            1.0,
            Color::WHITE,
            rgb(0.8, 0.4, 0.2),
            Color::gray(0.5),
            10.0,
            &mut c,
        );
        assert!((c.r - (0.4 + 0.5)).abs() < 1e-12);
        assert!((c.b - (0.1 + 0.5)).abs() < 1e-12);
        // Highlight falls off as cos^specpow.
        let mut c = Color::BLACK;
        lighting(
            0.0,
            0.5,
            Color::WHITE,
            Color::BLACK,
            Color::WHITE,
            2.0,
            &mut c,
        );
        assert!((c.g - 0.25).abs() < 1e-12);
    }

    #[test]
    fn refraction_through_a_slab_keeps_direction() {
        // Into glass and out again: the ray leaves parallel to how it came.
        let i = vec3(1.0, -1.0, 0.0).normalized();
        let n = vec3(0.0, 1.0, 0.0);
        let d1 = refract(1.0, 1.5, i, n, -i.dot(n)).unwrap();
        // Snell: sin(t) = sin(45)/1.5.
        let sin_t = (d1.x / d1.length()).abs();
        assert!((sin_t - (0.5f64.sqrt() / 1.5)).abs() < 1e-12);
        let d1 = d1.normalized();
        let d2 = refract(1.5, 1.0, d1, n, -d1.dot(n)).unwrap().normalized();
        assert!((d2 - i).length() < 1e-12);
    }

    #[test]
    fn total_internal_reflection_beyond_critical_angle() {
        let i = vec3(0.9, -0.1, 0.0).normalized();
        let n = vec3(0.0, 1.0, 0.0);
        assert!(refract(1.5, 1.0, i, n, -i.dot(n)).is_none());
    }
}
