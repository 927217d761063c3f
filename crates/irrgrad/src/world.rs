//! The renderable world: the committed Embree scene plus, per geometry, what shading needs
//! (reflectance, emission, the mesh for normals), the lights, the environment and the camera.
use crate::alpha::AlphaCutout;
use crate::bsdf::Bsdf;
use crate::camera::Camera;
use crate::embree::{self, BuildQuality, Coherence, Device, EmbreeError, Hit, HitFilter, Ray, SceneBuilder};
use crate::environment::{Environment, EnvironmentMap};
use crate::light::{AreaLight, EmitterShape, Light, LightId, LightSet};
use crate::pixel_filter::PixelFilter;
use crate::sample_clamp::SampleClamp;
use crate::scene::{AlphaMask, AreaEmission, Geometry, LightDesc, SceneDescription, Shape, TriangleMesh};
use crate::spheres::{FewSpheres, Sphere, FEW_SPHERES};
use crate::texture::Texture;
use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use std::sync::Arc;

/// What a hit surface is made of and how to find its normal.
#[derive(Debug)]
struct Surface {
    reflectance: Texture,
    bsdf: Bsdf,
    emission: Option<AreaEmission>,
    /// Its light: at top level the index into the world's lights; inside an object the rank
    /// among the object's emitting shapes (the instance adds its first light).
    light: Option<u32>,
    shape: SurfaceShape,
}

#[derive(Debug)]
enum SurfaceShape {
    /// A triangle mesh and, while the world's [`OUTWARD_TABLE_TRIANGLES`] last, each
    /// triangle's unit outward normal ([`mesh_outward_normal`]) tabulated, so that a hit reads
    /// it instead of computing it from the corners.
    Mesh {
        mesh: TriangleMesh,
        outward: Option<Vec<Vec3>>,
    },
    Sphere {
        center: Vec3,
        flip: bool,
    },
}

/// A top-level Embree geometry: a surface, or an instance of an object.
#[derive(Debug)]
enum TopLevel {
    Surface(Surface),
    Instance { object: usize, world_from_object: Mat4, normal_matrix: Mat3, first_light: u32 },
}

/// A shading point.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub position: Vec3,
    /// Unit geometric normal on the side the ray came from.
    pub geometric_normal: Vec3,
    /// Unit shading normal, on the same side as `geometric_normal`.
    pub normal: Vec3,
    /// Unit direction towards where the ray came from (the outgoing direction of shading).
    pub wo: Vec3,
    /// Diffuse albedo (the Lambertian part every integrator reads).
    pub reflectance: Vec3,
    /// The rest of the scattering, as seen from the ray's side (a dielectric's `eta` is the
    /// far side's index over the near side's).
    pub bsdf: Bsdf,
    /// Radiance emitted back along the ray (zero for non-emitters).
    pub emitted: Vec3,
    /// The hit emitter in [`World::lights`] and, on a triangle mesh, its triangle (for MIS
    /// weights of emission found by BSDF sampling); `None` for non-emitters.
    pub light: Option<LightId>,
    pub distance: f32,
    /// Which surface was hit: the top-level geometry and, inside an instance, the geometry
    /// of its object. Equal ids mean the same object (pixel selection compares them).
    pub surface_id: u64,
}

impl SurfaceHit {
    /// A ray origin just off the surface on the side of `direction`.
    pub fn spawn(&self, direction: Vec3) -> Vec3 {
        let n =
            if direction.dot(self.geometric_normal) >= 0.0 { self.geometric_normal } else { -self.geometric_normal };
        self.position + n * offset_scale(self.position)
    }
}

/// How far rays start off a surface: relative to the coordinates' magnitude (float precision).
fn offset_scale(p: Vec3) -> f32 {
    1e-4 * (1.0 + p.abs().max_element()) * 1e-1
}

/// The shadow ray from `origin` along unit `direction` to a point `distance` away, stopped
/// short of it by the self-intersection margin (`None` where nothing is left to test).
fn shadow_ray(origin: Vec3, direction: Vec3, distance: f32) -> Option<Ray> {
    let tfar = if distance.is_finite() { distance * (1.0 - 1e-4) - offset_scale(origin) } else { f32::INFINITY };
    (tfar > 0.0).then(|| Ray::segment(origin, direction, 0.0, tfar))
}

/// Errors while turning a description into a world.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    #[error(transparent)]
    Embree(#[from] EmbreeError),
    #[error("shape {index}: {source}")]
    Shape { index: usize, source: EmbreeError },
    #[error("the scene has no geometry")]
    Empty,
}

/// The area lights alone, as a second Embree scene: a ray that asks only which emission it
/// sees ([`Tracer::seen_emission`]) meets them here first, and the full scene is asked only
/// whether something hides the emitter it met (most such rays meet none).
struct EmitterScene {
    scene: embree::Scene,
    /// Light (index in [`LightSet::lights`]) of each geometry.
    light_of_geometry: Vec<u32>,
}

impl EmitterScene {
    /// `None` for a scene without area lights.
    fn new(device: &Device, lights: &[Light]) -> Result<Option<EmitterScene>, EmbreeError> {
        // Only camera rays ask it ([`Tracer::seen_emission`]).
        let mut builder = SceneBuilder::for_coherent_rays(device, BuildQuality::High)?;
        let mut light_of_geometry = Vec::new();
        for (index, light) in lights.iter().enumerate() {
            // An emitter no ray meets is not seen either.
            let Light::Area(area) = light else { continue };
            if !area.visible {
                continue;
            }
            match &area.shape {
                EmitterShape::Triangles { corners, .. } => {
                    let positions: Vec<Vec3> = corners.iter().flatten().copied().collect();
                    let indices: Vec<[u32; 3]> =
                        (0..corners.len() as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
                    builder.add_triangles(&positions, &indices)?;
                }
                EmitterShape::Sphere { center, radius, .. } => {
                    builder.add_spheres(&[Vec4::new(center.x, center.y, center.z, *radius)])?;
                }
            }
            light_of_geometry.push(index as u32);
        }
        if light_of_geometry.is_empty() {
            return Ok(None);
        }
        Ok(Some(EmitterScene { scene: builder.commit()?, light_of_geometry }))
    }
}

/// The world integrators trace against. `Send + Sync`.
pub struct World {
    scene: embree::Scene,
    /// Top-level spheres tested here rather than in `scene`, when there are few of them.
    spheres: FewSpheres,
    emitters: Option<EmitterScene>,
    top: Vec<TopLevel>,
    objects: Vec<Vec<Surface>>,
    pub lights: LightSet,
    /// Radiance of rays that leave the scene (the `infinite` lights: constants and maps).
    pub environment: Environment,
    pub camera: Camera,
    /// How camera samples spread about their pixel (the film's reconstruction filter).
    pub pixel_filter: PixelFilter,
    /// The film's limits on a camera sample's radiance.
    pub sample_clamp: SampleClamp,
    pub bounds: (Vec3, Vec3),
    /// [`crate::scene::scene_fingerprint`] of the description this world was built from
    /// (binds cache files and cached references to the scene).
    pub scene_fingerprint: u64,
}

/// Triangles of a world whose outward normals are tabulated ([`SurfaceShape::Mesh`]): 12 bytes
/// each, so at most 24 MB; the meshes beyond (the 10M-triangle terrain) compute them per hit.
const OUTWARD_TABLE_TRIANGLES: usize = 2 << 20;

/// `taken`: the shape's mesh moved out of the description ([`World::build_taking`]), else it
/// is copied. `table_budget`: triangles whose outward normals may still be tabulated. A sphere
/// with `few_spheres` is not added to Embree but returned, for the world to test itself
/// ([`crate::spheres`]; its geometry id is set by the caller).
fn add_shape(
    builder: &mut SceneBuilder,
    shape: &Shape,
    taken: Option<TriangleMesh>,
    table_budget: &mut usize,
    few_spheres: bool,
) -> Result<(Surface, Option<Sphere>), EmbreeError> {
    let mut analytic = None;
    let surface_shape = match &shape.geometry {
        Geometry::Triangles(mesh) => {
            let mesh = taken.unwrap_or_else(|| mesh.clone());
            let cutout = shape.alpha.as_ref().and_then(|mask| AlphaCutout::new(mask, &mesh));
            let filter = cutout.map(|c| Arc::new(c) as Arc<dyn HitFilter>);
            builder.add_triangles_filtered(&mesh.positions, &mesh.indices, filter)?;
            let count = mesh.indices.len();
            let outward = (count <= *table_budget).then(|| {
                *table_budget -= count;
                (0..count).map(|prim| mesh_outward_normal(&mesh, prim)).collect()
            });
            SurfaceShape::Mesh { mesh, outward }
        }
        Geometry::Sphere { center, radius, flip_orientation } => {
            let point = [Vec4::new(center.x, center.y, center.z, *radius)];
            if few_spheres {
                embree::check_spheres(&point)?;
                analytic = Some(Sphere { center: *center, radius: *radius, geom: 0 });
            } else {
                builder.add_spheres(&point)?;
            }
            SurfaceShape::Sphere { center: *center, flip: *flip_orientation }
        }
    };
    let surface = Surface {
        reflectance: Texture::Constant(Vec3::ZERO),
        bsdf: Bsdf::Diffuse,
        emission: shape.emission,
        light: None,
        shape: surface_shape,
    };
    Ok((surface, analytic))
}

/// World triangles above which the top-level BVH is built at medium quality: Embree's high
/// quality (spatial splits) needs about a third more build memory, which on the 10M-triangle
/// terrain is more than its computed normals take (`scene::normals`), and twice the build time.
const HIGH_QUALITY_MAX_TRIANGLES: usize = 4_000_000;

/// Build quality of the top-level scene: high unless its own meshes are huge.
fn top_level_quality(desc: &SceneDescription) -> BuildQuality {
    if Shape::triangles_in(&desc.shapes) > HIGH_QUALITY_MAX_TRIANGLES {
        BuildQuality::Medium
    } else {
        BuildQuality::High
    }
}

/// The unit normal of triangle `prim` on its outward (emitting) side.
fn mesh_outward_normal(mesh: &TriangleMesh, prim: usize) -> Vec3 {
    let [i0, i1, i2] = mesh.indices[prim].map(|i| i as usize);
    let (p0, p1, p2) = (mesh.positions[i0], mesh.positions[i1], mesh.positions[i2]);
    let mut n = (p1 - p0).cross(p2 - p0).normalize_or_zero();
    if let Some(ns) = &mesh.normals {
        if n.dot(ns[i0] + ns[i1] + ns[i2]) < 0.0 {
            n = -n;
        }
    } else if mesh.flip_orientation {
        n = -n;
    }
    n
}

/// A world-space emitter for each emitting shape, transformed by `world_from_object`, with the
/// light samples per camera sample its `AreaLightSource` asked for.
fn area_light(shape: &Shape, emission: AreaEmission, m: &Mat4) -> AreaLight {
    match &shape.geometry {
        Geometry::Triangles(mesh) => {
            let normal_matrix = Mat3::from_mat4(*m).inverse().transpose();
            let corners =
                mesh.indices.iter().map(|t| t.map(|i| m.transform_point3(mesh.positions[i as usize]))).collect();
            let normals = (0..mesh.indices.len())
                .map(|i| (normal_matrix * mesh_outward_normal(mesh, i)).normalize_or_zero())
                .collect();
            AreaLight {
                samples: emission.samples.max(1),
                visible: !shape.alpha.as_ref().is_some_and(AlphaMask::keeps_nothing),
                ..AreaLight::triangles(corners, normals, emission.radiance, emission.two_sided)
            }
        }
        Geometry::Sphere { center, radius, flip_orientation } => {
            let scale = Mat3::from_mat4(*m).determinant().abs().cbrt();
            AreaLight {
                shape: EmitterShape::Sphere {
                    center: m.transform_point3(*center),
                    radius: radius * scale,
                    inward: *flip_orientation,
                },
                radiance: emission.radiance,
                two_sided: emission.two_sided,
                samples: emission.samples.max(1),
                visible: true,
            }
        }
    }
}

/// The surface coordinates (u, v) of a hit: a mesh's interpolated `uvs`, or pbrt's default
/// (0,0), (1,0), (1,1) per triangle; a sphere's (φ/2π, θ/π) about its centre in its own space
/// (pbrt: φ = atan2(y, x), v = 0 at −z).
fn surface_uv(shape: &SurfaceShape, hit: &Hit, position: Vec3, world_from_object: Option<&Mat4>) -> Vec2 {
    let (b1, b2) = (hit.u, hit.v);
    match shape {
        SurfaceShape::Mesh { mesh, .. } => {
            crate::scene::triangle_uv(mesh.uvs.as_deref(), mesh.indices[hit.prim as usize], b1, b2)
                .expect("a mesh's uvs cover its vertices")
        }
        SurfaceShape::Sphere { center, .. } => {
            let local = match world_from_object {
                Some(m) => m.inverse().transform_point3(position),
                None => position,
            };
            let d = (local - *center).normalize_or_zero();
            let phi = d.y.atan2(d.x);
            let phi = if phi < 0.0 { phi + std::f32::consts::TAU } else { phi };
            Vec2::new(phi / std::f32::consts::TAU, 1.0 - d.z.clamp(-1.0, 1.0).acos() / std::f32::consts::PI)
        }
    }
}

impl World {
    /// A world of `desc` at `width`×`height` on a default device, for unit tests (the device
    /// must outlive the world, so it comes back too).
    #[cfg(test)]
    pub(crate) fn for_test(desc: &SceneDescription, width: u32, height: u32) -> (Device, World) {
        let device = Device::new("").expect("an Embree device");
        let world = World::build(&device, desc, width, height).expect("a world");
        (device, world)
    }

    /// Builds the Embree scene and the shading data. `width`/`height` size the camera.
    pub fn build(device: &Device, desc: &SceneDescription, width: u32, height: u32) -> Result<World, WorldError> {
        Self::build_from(device, desc, width, height, Vec::new(), crate::scene::scene_fingerprint(desc))
    }

    /// [`World::build`] that moves the meshes of `desc`'s non-emitting world shapes into the
    /// world instead of copying them (they are left empty in `desc`): the copy would hold the
    /// geometry twice at the BVH build's memory peak (the 10M-triangle terrain's RSS target).
    pub fn build_taking(
        device: &Device,
        desc: &mut SceneDescription,
        width: u32,
        height: u32,
    ) -> Result<World, WorldError> {
        let fingerprint = crate::scene::scene_fingerprint(desc);
        let taken = desc
            .shapes
            .iter_mut()
            .map(|s| match (&mut s.geometry, s.emission) {
                (Geometry::Triangles(m), None) => Some(std::mem::take(m)),
                _ => None,
            })
            .collect();
        Self::build_from(device, desc, width, height, taken, fingerprint)
    }

    fn build_from(
        device: &Device,
        desc: &SceneDescription,
        width: u32,
        height: u32,
        mut taken: Vec<Option<TriangleMesh>>,
        scene_fingerprint: u64,
    ) -> Result<World, WorldError> {
        let reflectance = |s: &Shape| {
            desc.materials.get(s.material).map(|m| m.reflectance.clone()).unwrap_or(Texture::Constant(Vec3::splat(0.5)))
        };
        let bsdf = |s: &Shape| desc.materials.get(s.material).map(|m| m.bsdf).unwrap_or_default();
        let mut lights = Vec::new();

        let mut table_budget = OUTWARD_TABLE_TRIANGLES;
        let mut objects = Vec::with_capacity(desc.objects.len());
        let mut object_scenes = Vec::with_capacity(desc.objects.len());
        for object in &desc.objects {
            let mut builder = SceneBuilder::new(device, BuildQuality::High)?;
            let mut surfaces = Vec::new();
            let mut emitters = 0;
            for (index, shape) in object.shapes.iter().enumerate() {
                let (mut s, _) = add_shape(&mut builder, shape, None, &mut table_budget, false)
                    .map_err(|source| WorldError::Shape { index, source })?;
                s.reflectance = reflectance(shape);
                s.bsdf = bsdf(shape);
                if shape.emission.is_some() {
                    s.light = Some(emitters);
                    emitters += 1;
                }
                surfaces.push(s);
            }
            objects.push(surfaces);
            object_scenes.push(if object.shapes.is_empty() { None } else { Some(Arc::new(builder.commit()?)) });
        }

        let mut builder = SceneBuilder::new(device, top_level_quality(desc))?;
        let mut top = Vec::new();
        // Few top-level spheres are tested here, none in Embree (`spheres.rs`): their surfaces
        // take the geometry ids after Embree's, their lights keep their place.
        let is_sphere = |s: &Shape| matches!(s.geometry, Geometry::Sphere { .. });
        let few = (1..=FEW_SPHERES).contains(&desc.shapes.iter().filter(|s| is_sphere(s)).count());
        let mut deferred = Vec::new();
        for (index, shape) in desc.shapes.iter().enumerate() {
            let mesh = taken.get_mut(index).and_then(Option::take);
            let (mut s, sphere) = add_shape(&mut builder, shape, mesh, &mut table_budget, few)
                .map_err(|source| WorldError::Shape { index, source })?;
            s.reflectance = reflectance(shape);
            s.bsdf = bsdf(shape);
            if let Some(e) = shape.emission {
                s.light = Some(lights.len() as u32);
                lights.push(Light::Area(area_light(shape, e, &Mat4::IDENTITY)));
            }
            match sphere {
                Some(sphere) => deferred.push((sphere, s)),
                None => top.push(TopLevel::Surface(s)),
            }
        }
        for inst in &desc.instances {
            let Some(child) = &object_scenes[inst.object] else { continue };
            let m = inst.world_from_object;
            builder.add_instance(child, glam::Affine3A::from_mat4(m))?;
            let first_light = lights.len() as u32;
            for shape in &desc.objects[inst.object].shapes {
                if let Some(e) = shape.emission {
                    lights.push(Light::Area(area_light(shape, e, &m)));
                }
            }
            top.push(TopLevel::Instance {
                object: inst.object,
                world_from_object: m,
                normal_matrix: Mat3::from_mat4(m).inverse().transpose(),
                first_light,
            });
        }
        let mut spheres = Vec::new();
        for (sphere, surface) in deferred {
            spheres.push(Sphere { geom: top.len() as u32, ..sphere });
            top.push(TopLevel::Surface(surface));
        }
        if top.is_empty() {
            return Err(WorldError::Empty);
        }
        let scene = builder.commit()?;
        let spheres = FewSpheres::new(spheres);
        let bounds = spheres.grow(scene.bounds());
        let radius = ((bounds.1 - bounds.0).length() * 0.5).max(1e-3);

        let mut environment = Environment::default();
        for l in &desc.lights {
            match *l {
                LightDesc::Point { position, intensity } => lights.push(Light::Point { position, intensity }),
                LightDesc::Spot { position, direction, intensity, cos_total, cos_falloff_start, falloff } => {
                    lights.push(Light::Spot { position, direction, intensity, cos_total, cos_falloff_start, falloff })
                }
                LightDesc::Distant { direction, irradiance } => lights.push(Light::Distant { direction, irradiance }),
                LightDesc::Infinite { radiance } => environment.constant += radiance,
                LightDesc::InfiniteMap { ref image, layout, scale, world_from_light, .. } => {
                    environment.maps.push(EnvironmentMap::new(image.clone(), layout, scale, world_from_light))
                }
            }
        }
        let emitters = EmitterScene::new(device, &lights)?;
        Ok(World {
            scene,
            spheres,
            emitters,
            top,
            objects,
            lights: LightSet::new(lights, radius),
            environment,
            camera: Camera::new(&desc.camera, width, height),
            pixel_filter: PixelFilter::new(&desc.film.filter),
            sample_clamp: desc.film.clamp,
            bounds,
            scene_fingerprint,
        })
    }

    /// The ray tracer's code path (what decides the rounding of every hit).
    pub fn code_path(&self) -> embree::CodePath {
        self.scene.code_path()
    }

    /// A tracer that counts the rays one task traces (no shared counter on the hot path).
    pub fn tracer(&self) -> Tracer<'_> {
        Tracer { world: self, rays: 0 }
    }

    /// The closest hit along `ray`: Embree's, or a sphere's nearer than it.
    fn closest_hit(&self, ray: &Ray, coherence: Coherence) -> Option<Hit> {
        self.nearer_sphere(ray, self.scene.intersect(ray, coherence))
    }

    /// `hit`, Embree's closest hit along `ray`, or the nearer of the few spheres this world
    /// tests itself.
    fn nearer_sphere(&self, ray: &Ray, hit: Option<Hit>) -> Option<Hit> {
        if self.spheres.is_empty() {
            return hit;
        }
        let tfar = hit.as_ref().map_or(ray.tfar, |h| h.t);
        match self.spheres.closest(ray, tfar) {
            Some((t, s)) => {
                let ng = s.normal_at(ray.origin + ray.direction * t);
                Some(Hit { t, u: 0.0, v: 0.0, ng, geom: s.geom, prim: 0, instance: None })
            }
            None => hit,
        }
    }

    /// The radiance `ray` receives from `hit`, a hit of the emitters' own scene: the emission of
    /// the light it meets, zero from the back of a one-sided emitter (nothing in front tested).
    fn emission_met(&self, ray: &Ray, hit: &Hit) -> Vec3 {
        let Some(emitters) = &self.emitters else { return Vec3::ZERO };
        let light = emitters.light_of_geometry[hit.geom as usize];
        let Light::Area(area) = &self.lights.lights[light as usize] else { return Vec3::ZERO };
        let normal = match &area.shape {
            EmitterShape::Triangles { normals, .. } => normals[hit.prim as usize],
            EmitterShape::Sphere { center, inward, .. } => {
                let n = (ray.origin + ray.direction * hit.t - *center).normalize_or_zero();
                if *inward {
                    -n
                } else {
                    n
                }
            }
        };
        area.emitted(normal, -ray.direction)
    }

    fn shade(&self, ray: &Ray, hit: &Hit) -> SurfaceHit {
        let position = ray.origin + ray.direction * hit.t;
        let top = &self.top[hit.instance.unwrap_or(hit.geom) as usize];
        let (surface, to_world, first_light) = match (hit.instance, top) {
            (Some(_), TopLevel::Instance { object, world_from_object, normal_matrix, first_light }) => {
                (&self.objects[*object][hit.geom as usize], Some((world_from_object, normal_matrix)), *first_light)
            }
            (_, TopLevel::Surface(s)) => (s, None, 0),
            (None, TopLevel::Instance { object, .. }) => (&self.objects[*object][0], None, 0),
        };
        // Outward normal (pbrt's orientation rule) and shading normal, in object space.
        let (outward, shading) = match &surface.shape {
            SurfaceShape::Mesh { mesh, outward } => {
                let prim = hit.prim as usize;
                let outward = match outward {
                    Some(table) => table[prim],
                    None => mesh_outward_normal(mesh, prim),
                };
                let shading = mesh.normals.as_ref().map(|ns| {
                    let [i0, i1, i2] = mesh.indices[prim].map(|i| i as usize);
                    (ns[i0] * (1.0 - hit.u - hit.v) + ns[i1] * hit.u + ns[i2] * hit.v).normalize_or_zero()
                });
                (outward, shading)
            }
            SurfaceShape::Sphere { center, flip, .. } => {
                let local = match to_world {
                    Some((m, _)) => m.inverse().transform_point3(position),
                    None => position,
                };
                let n = (local - *center).normalize_or_zero();
                (if *flip { -n } else { n }, None)
            }
        };
        let (outward, shading) = match to_world {
            Some((_, nm)) => ((*nm * outward).normalize_or_zero(), shading.map(|s| (*nm * s).normalize_or_zero())),
            None => (outward, shading),
        };
        let towards_viewer = -ray.direction;
        let geometric_normal = if outward.dot(towards_viewer) >= 0.0 { outward } else { -outward };
        let normal = match shading {
            Some(s) if s != Vec3::ZERO => {
                if s.dot(geometric_normal) >= 0.0 {
                    s
                } else {
                    -s
                }
            }
            _ => geometric_normal,
        };
        let reflectance = match &surface.reflectance {
            Texture::Constant(c) => *c,
            texture => texture.evaluate(surface_uv(&surface.shape, hit, position, to_world.map(|(m, _)| m))),
        };
        let front = outward.dot(towards_viewer) >= 0.0;
        let emitted = match surface.emission {
            Some(e) if e.two_sided || outward.dot(towards_viewer) > 0.0 => e.radiance,
            _ => Vec3::ZERO,
        };
        let bsdf = match surface.bsdf {
            Bsdf::Dielectric { eta, reflect, transmit } if !front => {
                Bsdf::Dielectric { eta: 1.0 / eta, reflect, transmit }
            }
            b => b,
        };
        let surface_id = match hit.instance {
            Some(instance) => ((instance as u64) << 32) | (hit.geom as u64 + 1),
            None => (hit.geom as u64) << 32,
        };
        SurfaceHit {
            position,
            geometric_normal,
            normal,
            wo: towards_viewer,
            reflectance,
            bsdf,
            emitted,
            light: surface.light.map(|l| LightId {
                light: l + first_light,
                triangle: matches!(surface.shape, SurfaceShape::Mesh { .. }).then_some(hit.prim),
            }),
            distance: hit.t,
            surface_id,
        }
    }

    /// The Embree scene (for the benchmark's raw-Embree baseline). A world with a few
    /// spheres tests them itself ([`World::few_spheres`]): they are not in it.
    pub fn embree_scene(&self) -> &embree::Scene {
        &self.scene
    }

    /// The top-level spheres this world tests itself, not Embree (empty when Embree has them).
    pub fn few_spheres(&self) -> &FewSpheres {
        &self.spheres
    }

    /// Number of top-level geometries (meshes, spheres and instances).
    pub fn geometry_count(&self) -> usize {
        self.top.len()
    }
}

/// Traces rays against a world and counts them; one per task, summed afterwards.
pub struct Tracer<'w> {
    pub world: &'w World,
    pub rays: u64,
}

impl Tracer<'_> {
    /// The closest surface along the ray, shaded.
    pub fn intersect(&mut self, ray: &Ray, coherence: Coherence) -> Option<SurfaceHit> {
        let hit = self.closest_hit(ray, coherence)?;
        Some(self.world.shade(ray, &hit))
    }

    /// The closest surface along the ray, not yet shaded ([`Tracer::shade`]): one ray counted.
    pub fn closest_hit(&mut self, ray: &Ray, coherence: Coherence) -> Option<Hit> {
        self.rays += 1;
        self.world.closest_hit(ray, coherence)
    }

    /// The closest surfaces along up to sixteen rays (`rays[..16]`; lane i answers `rays[i]`),
    /// not yet shaded ([`Tracer::shade`]): Embree asked once for the packet (incoherent rays
    /// that leave one point together share its traversal), then the few spheres lane by lane.
    pub fn closest_hits16(&mut self, rays: &[Ray]) -> [Option<Hit>; 16] {
        let rays = &rays[..rays.len().min(16)];
        self.rays += rays.len() as u64;
        let mut hits = self.world.scene.intersect16(rays, Coherence::Incoherent);
        for (ray, hit) in rays.iter().zip(&mut hits) {
            *hit = self.world.nearer_sphere(ray, *hit);
        }
        hits
    }

    /// The surface `hit` that `ray` met, shaded.
    pub fn shade(&self, ray: &Ray, hit: &Hit) -> SurfaceHit {
        self.world.shade(ray, hit)
    }

    /// The emission seen directly along `ray`: its first hit's [`SurfaceHit::emitted`], zero
    /// where it escapes (the environment is not counted). The emitters' own Embree scene is
    /// asked first; only where it meets the emitting side of one is the full scene asked
    /// whether something lies in front, an occlusion query, not a shaded hit.
    pub fn seen_emission(&mut self, ray: &Ray) -> Vec3 {
        let Some(emitters) = &self.world.emitters else { return Vec3::ZERO };
        self.rays += 1;
        let Some(hit) = emitters.scene.intersect(ray, Coherence::Coherent) else { return Vec3::ZERO };
        let emitted = self.world.emission_met(ray, &hit);
        // The camera ray's own segment: asked of the robust BVH, as the ray itself.
        if emitted == Vec3::ZERO || self.occluded_as(ray.origin, ray.direction, hit.t, Coherence::Coherent) {
            return Vec3::ZERO;
        }
        emitted
    }

    /// [`Tracer::seen_emission`] of up to eight rays (`rays[..8]`; lane i answers `rays[i]`):
    /// the emitters' scene asked in one Embree packet, then the segments to the emitters met in
    /// another. Rays through one pixel (an outline pixel's positions) share the traversals.
    pub fn seen_emission8(&mut self, rays: &[Ray]) -> [Vec3; 8] {
        let mut seen = [Vec3::ZERO; 8];
        let Some(emitters) = &self.world.emitters else { return seen };
        let rays = &rays[..rays.len().min(8)];
        self.rays += rays.len() as u64;
        let hits = emitters.scene.intersect8(rays, Coherence::Coherent);
        let (mut segments, mut lanes, mut count) = ([Ray::new(Vec3::ZERO, Vec3::Z); 8], [0; 8], 0);
        for (i, (ray, hit)) in rays.iter().zip(&hits).enumerate() {
            let Some(hit) = hit else { continue };
            let emitted = self.world.emission_met(ray, hit);
            if emitted == Vec3::ZERO {
                continue;
            }
            // The test of `occluded_as`: the few spheres here, the rest in the packet.
            self.rays += 1;
            seen[i] = emitted;
            match shadow_ray(ray.origin, ray.direction, hit.t) {
                Some(segment) if self.world.spheres.occludes(&segment) => seen[i] = Vec3::ZERO,
                Some(segment) => {
                    (segments[count], lanes[count]) = (segment, i);
                    count += 1;
                }
                None => {}
            }
        }
        if count > 0 {
            let blocked = self.world.scene.occluded8(&segments[..count], Coherence::Coherent);
            for (&lane, _) in lanes.iter().zip(blocked).take(count).filter(|(_, b)| *b) {
                seen[lane] = Vec3::ZERO;
            }
        }
        seen
    }

    /// Whether the segment from `origin` along unit `direction` is blocked before `distance`
    /// (a shadow ray, incoherent).
    pub fn occluded(&mut self, origin: Vec3, direction: Vec3, distance: f32) -> bool {
        self.occluded_as(origin, direction, distance, Coherence::Incoherent)
    }

    /// [`Tracer::occluded`] for a segment traced as `coherence`.
    fn occluded_as(&mut self, origin: Vec3, direction: Vec3, distance: f32, coherence: Coherence) -> bool {
        self.rays += 1;
        match shadow_ray(origin, direction, distance) {
            Some(ray) => self.world.spheres.occludes(&ray) || self.world.scene.occluded(&ray, coherence),
            None => false,
        }
    }

    /// [`Tracer::occluded`] for up to four segments `(origin, direction, distance)` at once, as
    /// one Embree packet (shadow rays from one hit to one light). Lane i answers `segments[i]`.
    pub fn occluded4(&mut self, segments: &[(Vec3, Vec3, f32)]) -> [bool; 4] {
        self.rays += segments.len().min(4) as u64;
        let rays: [Option<Ray>; 4] =
            std::array::from_fn(|i| segments.get(i).and_then(|&(o, d, distance)| shadow_ray(o, d, distance)));
        // Lanes a sphere blocks leave the packet.
        let by_sphere = rays.map(|r| r.is_some_and(|r| self.world.spheres.occludes(&r)));
        let rays = std::array::from_fn(|i| rays[i].filter(|_| !by_sphere[i]));
        if rays.iter().all(Option::is_none) {
            return by_sphere;
        }
        let by_scene = self.world.scene.occluded4(&rays, Coherence::Incoherent);
        std::array::from_fn(|i| by_sphere[i] || by_scene[i])
    }
}
