//! The one safe wrapper around Embree, and the only module with `unsafe`.
//!
//! `Device` owns an Embree device and turns its error callback into `Result`s. A `SceneBuilder`
//! copies validated geometry into Embree-owned buffers; `commit` yields an immutable `Scene` that is
//! `Send + Sync` and answers `intersect` / `occluded` for single rays. Only those two calls differ
//! between Embree 3 and 4 (`cfg(embree3)` / `cfg(embree4)`, emitted by `build.rs`).

mod code_path;
pub mod sys;

pub use code_path::{DeviceConfig, Isa, CONFIG_ENV};

use glam::{Affine3A, Vec3, Vec4};
use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr::null_mut;
use std::sync::{Arc, Mutex};

/// Errors from Embree or from geometry rejected before it reaches Embree.
#[derive(Debug, thiserror::Error)]
pub enum EmbreeError {
    #[error("Embree device could not be created: {0}")]
    DeviceCreation(String),
    #[error("Embree runtime version {runtime} does not match the header the bindings came from ({header})")]
    VersionMismatch { runtime: String, header: String },
    #[error("Embree error: {0}")]
    Runtime(String),
    #[error("invalid geometry: {0}")]
    InvalidGeometry(String),
    #[error("Embree configuration: {0}")]
    Config(String),
}

/// The Embree version the bindings were generated from, as "major.minor.patch".
pub fn header_version() -> String {
    format!("{}.{}.{}", sys::RTC_VERSION_MAJOR, sys::RTC_VERSION_MINOR, sys::RTC_VERSION_PATCH)
}

/// Size in bytes of `RTCRayHit` as Rust sees it (the header's layout, whatever the version).
pub fn ray_hit_size() -> usize {
    std::mem::size_of::<sys::RTCRayHit>()
}

/// Sets flush-to-zero and denormals-are-zero in the calling thread, as Embree asks of every
/// rendering thread (denormals make traversal slow).
pub fn enable_flush_to_zero() {
    #[cfg(target_arch = "x86_64")]
    #[allow(deprecated)]
    // SAFETY: reading and writing MXCSR only changes this thread's floating-point modes; bits
    // 0x8040 are FTZ and DAZ, which do not raise exceptions.
    unsafe {
        use std::arch::x86_64::{_mm_getcsr, _mm_setcsr};
        _mm_setcsr(_mm_getcsr() | 0x8040);
    }
}

/// Where Embree's error callback leaves the first error it reports.
struct ErrorSlot(Mutex<Option<String>>);

struct DeviceInner {
    raw: sys::RTCDevice,
    errors: Box<ErrorSlot>,
    config: DeviceConfig,
}

// SAFETY: Embree devices are thread-safe; the error slot is behind a Mutex.
unsafe impl Send for DeviceInner {}
// SAFETY: as above.
unsafe impl Sync for DeviceInner {}

impl Drop for DeviceInner {
    fn drop(&mut self) {
        // SAFETY: `raw` came from rtcNewDevice and is released exactly once, here.
        unsafe { sys::rtcReleaseDevice(self.raw) };
    }
}

impl DeviceInner {
    /// Takes the error the callback stored since the last check.
    fn check(&self) -> Result<(), EmbreeError> {
        match self.errors.0.lock().map(|mut e| e.take()) {
            Ok(Some(msg)) => Err(EmbreeError::Runtime(msg)),
            _ => Ok(()),
        }
    }
}

extern "C" fn on_error(user: *mut c_void, code: sys::RTCError, msg: *const c_char) {
    if user.is_null() {
        return;
    }
    // SAFETY: `user` is the `ErrorSlot` boxed in `DeviceInner`, which outlives the device.
    let slot = unsafe { &*(user as *const ErrorSlot) };
    let text = if msg.is_null() {
        String::from("(no message)")
    } else {
        // SAFETY: Embree passes a NUL-terminated string valid for this call.
        unsafe { CStr::from_ptr(msg) }.to_string_lossy().into_owned()
    };
    if let Ok(mut e) = slot.0.lock() {
        e.get_or_insert(format!("{text} (code {code})"));
    }
}

/// An Embree device. Cheap to clone; scenes keep it alive.
#[derive(Clone)]
pub struct Device {
    inner: Arc<DeviceInner>,
    /// Scenes built on this device trace every ray in Embree's robust mode, with no fast twin
    /// ([`Device::watertight`]).
    watertight: bool,
}

impl Device {
    /// Creates a device with Embree's configuration string (e.g. `""` or `"threads=1"`), its code
    /// path pinned ([`DeviceConfig::resolve`]), and checks that the runtime library is the version
    /// the bindings were generated from.
    pub fn new(config: &str) -> Result<Device, EmbreeError> {
        Device::with_config(DeviceConfig::resolve(&[config])?)
    }

    /// Creates a device as [`Device::new`] does with `--embree-config`'s value `flag` and
    /// [`CONFIG_ENV`] applied ([`DeviceConfig::from_environment`]).
    pub fn from_environment(flag: Option<&str>) -> Result<Device, EmbreeError> {
        Device::with_config(DeviceConfig::from_environment("", flag)?)
    }

    /// Creates a device with a resolved configuration.
    fn with_config(config: DeviceConfig) -> Result<Device, EmbreeError> {
        let cfg = CString::new(config.text()).map_err(|_| EmbreeError::DeviceCreation("NUL in config".into()))?;
        // SAFETY: `cfg` is a valid C string for the duration of the call.
        let raw = unsafe { sys::rtcNewDevice(cfg.as_ptr()) };
        if raw.is_null() {
            // SAFETY: querying the error of a null device is allowed and returns the last error.
            let code = unsafe { sys::rtcGetDeviceError(null_mut()) };
            return Err(EmbreeError::DeviceCreation(format!(
                "rtcNewDevice(\"{}\") failed (code {code})",
                config.text()
            )));
        }
        let errors = Box::new(ErrorSlot(Mutex::new(None)));
        let user = &*errors as *const ErrorSlot as *mut c_void;
        // SAFETY: `raw` is a live device; `user` points into a Box owned by the same DeviceInner,
        // so it outlives every callback.
        unsafe { sys::rtcSetDeviceErrorFunction(raw, Some(on_error), user) };
        let device = Device { inner: Arc::new(DeviceInner { raw, errors, config }), watertight: false };
        let runtime = device.version();
        let (major, minor) = (runtime / 10000, (runtime / 100) % 100);
        if major != sys::RTC_VERSION_MAJOR as i64 || minor != sys::RTC_VERSION_MINOR as i64 {
            return Err(EmbreeError::VersionMismatch {
                runtime: format!("{}.{}.{}", major, minor, runtime % 100),
                header: header_version(),
            });
        }
        Ok(device)
    }

    /// The same device, whose scenes built from now on trace every ray watertight (`on`) or
    /// only coherent ones (the default). Every scene's BVH is built in Embree's robust mode
    /// (`RTC_SCENE_FLAG_ROBUST`: no ray slips between two triangles that share an edge); by
    /// default a scene of at most [`FAST_TWIN_MAX_TRIANGLES`] triangles also gets a twin
    /// without it, over the same geometry, for incoherent rays ([`Scene::intersect`]).
    pub fn watertight(self, on: bool) -> Device {
        Device { watertight: on, ..self }
    }

    /// Whether scenes built on this device trace every ray watertight ([`Device::watertight`]).
    pub fn is_watertight(&self) -> bool {
        self.watertight
    }

    /// The configuration the device was created with.
    pub fn config(&self) -> &DeviceConfig {
        &self.inner.config
    }

    /// The code path the device's kernels run: what decides its results' rounding, with
    /// [`Device::version`] and whether its scenes are watertight.
    pub fn code_path(&self) -> CodePath {
        CodePath { version: self.version() as u32, isa: self.inner.config.isa, watertight: self.watertight }
    }

    /// The runtime library's version as Embree encodes it (e.g. 31305 for 3.13.5).
    pub fn version(&self) -> i64 {
        // SAFETY: the device is live; the property query has no other preconditions.
        unsafe { sys::rtcGetDeviceProperty(self.inner.raw, sys::RTC_DEVICE_PROPERTY_VERSION) as i64 }
    }

    /// The runtime version as "major.minor.patch".
    pub fn version_string(&self) -> String {
        let v = self.version();
        format!("{}.{}.{}", v / 10000, (v / 100) % 100, v % 100)
    }
}

/// What decides the bits of Embree's answers: the library version, the code path it runs and
/// the scenes' robust mode. Two devices with equal `CodePath`s give the same hits for the same
/// rays and geometry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CodePath {
    /// Embree's encoded version (e.g. 31305 for 3.13.5).
    pub version: u32,
    pub isa: Isa,
    /// Scenes in Embree's robust mode ([`Device::watertight`]).
    pub watertight: bool,
}

impl std::fmt::Display for CodePath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.version;
        write!(f, "Embree {}.{}.{} {}", v / 10000, (v / 100) % 100, v % 100, self.isa)?;
        if self.watertight {
            write!(f, " watertight")?;
        }
        Ok(())
    }
}

/// `RTC_INVALID_GEOMETRY_ID` (a cast macro bindgen cannot translate).
const INVALID_ID: u32 = u32::MAX;

/// Identifies a geometry inside one scene (Embree's geomID).
pub type GeomId = u32;

/// A ray: origin, direction (need not be normalised) and the parametric interval [tnear, tfar].
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub origin: Vec3,
    pub direction: Vec3,
    pub tnear: f32,
    pub tfar: f32,
}

impl Ray {
    pub fn new(origin: Vec3, direction: Vec3) -> Ray {
        Ray { origin, direction, tnear: 0.0, tfar: f32::INFINITY }
    }
    pub fn segment(origin: Vec3, direction: Vec3, tnear: f32, tfar: f32) -> Ray {
        Ray { origin, direction, tnear, tfar }
    }
}

/// The closest hit along a ray. `ng` is Embree's unnormalised geometric normal in the space of the
/// hit geometry (object space for instanced geometry).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub u: f32,
    pub v: f32,
    pub ng: Vec3,
    pub geom: GeomId,
    pub prim: u32,
    /// The instance geometry in the top-level scene, when the hit is inside an instance.
    pub instance: Option<GeomId>,
}

/// Which of the hits Embree finds on a geometry count (alpha cut-outs): a hit it refuses is
/// passed through, and the ray goes on to the next surface. Embree calls it during traversal,
/// from any thread, for rays traced alone and in packets; it must not panic.
pub trait HitFilter: Send + Sync {
    /// Whether the hit of the ray from `origin` along `direction` (in the geometry's space) on
    /// triangle `prim`, at barycentric coordinates (`u`, `v`), counts.
    fn keeps(&self, prim: u32, u: f32, v: f32, origin: Vec3, direction: Vec3) -> bool;
}

/// Embree's filter callback for a geometry with a [`HitFilter`] (its user data): clears the
/// valid flag of each active lane whose hit the filter refuses.
unsafe extern "C" fn filter_hits(args: *const sys::RTCFilterFunctionNArguments) {
    // SAFETY: Embree passes arguments valid for the call: `valid` has N lanes, `ray` and `hit`
    // are blocks of N lanes per field (RTCRayN: origin x, y, z, tnear, direction x, y, z, …;
    // RTCHitN: Ng x, y, z, u, v, primID, …; rtcore_ray.h, the same in Embree 3 and 4), and the
    // user pointer is the boxed filter `add_triangles_filtered` set, which the scene keeps alive.
    let (valid, ray, hit, filter) = unsafe {
        let args = &*args;
        let n = args.N as usize;
        (
            std::slice::from_raw_parts_mut(args.valid, n),
            std::slice::from_raw_parts(args.ray as *const f32, 7 * n),
            std::slice::from_raw_parts(args.hit as *const f32, 6 * n),
            &*(args.geometryUserPtr as *const Arc<dyn HitFilter>),
        )
    };
    let n = valid.len();
    for (i, lane) in valid.iter_mut().enumerate().filter(|(_, v)| **v != 0) {
        let origin = Vec3::new(ray[i], ray[n + i], ray[2 * n + i]);
        let direction = Vec3::new(ray[4 * n + i], ray[5 * n + i], ray[6 * n + i]);
        if !filter.keeps(hit[5 * n + i].to_bits(), hit[3 * n + i], hit[4 * n + i], origin, direction) {
            *lane = 0;
        }
    }
}

/// Whether a batch of rays is coherent (camera rays) or not (bounces): a traversal hint, and
/// which BVH traces them ([`Device::watertight`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Coherence {
    Incoherent,
    Coherent,
}

/// BVH build quality.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BuildQuality {
    Low,
    Medium,
    High,
}

/// Triangles a scene may hold and still get a fast twin ([`Device::watertight`]): the twin's
/// BVH takes about as much memory again as the robust one's, so the largest meshes (the
/// 10M-triangle terrain) keep one BVH and trace every ray watertight.
pub const FAST_TWIN_MAX_TRIANGLES: usize = 2 << 20;

/// An uncommitted scene. Geometry is copied into Embree-owned buffers as it is added.
pub struct SceneBuilder {
    device: Device,
    /// The scene in Embree's robust mode.
    raw: sys::RTCScene,
    /// The same geometries without robust mode ([`Device::watertight`]); committed only if the
    /// scene stays within [`FAST_TWIN_MAX_TRIANGLES`].
    fast: Option<sys::RTCScene>,
    triangles: usize,
    children: Vec<Arc<Scene>>,
    /// The filters of its geometries, whose addresses Embree holds as user data.
    #[allow(clippy::vec_box, reason = "Embree holds each box's address: the boxes must not move with the Vec")]
    filters: Vec<Box<Arc<dyn HitFilter>>>,
}

/// Refuses an empty sphere set and spheres (centre, radius) that are not finite or whose radius
/// is not positive: what [`SceneBuilder::add_spheres`] accepts, and what the world asks of the
/// spheres it tests itself.
pub fn check_spheres(spheres: &[Vec4]) -> Result<(), EmbreeError> {
    if spheres.is_empty() {
        return Err(EmbreeError::InvalidGeometry("empty sphere set".into()));
    }
    match spheres.iter().position(|s| !s.is_finite() || s.w <= 0.0) {
        Some(i) => Err(EmbreeError::InvalidGeometry(format!("sphere {i} is invalid: {}", spheres[i]))),
        None => Ok(()),
    }
}

/// A new, empty Embree scene with build quality `quality` and flags `flags`.
fn new_scene(
    device: &Device,
    quality: sys::RTCBuildQuality,
    flags: sys::RTCSceneFlags,
) -> Result<sys::RTCScene, EmbreeError> {
    // SAFETY: the device is live.
    let raw = unsafe { sys::rtcNewScene(device.inner.raw) };
    device.inner.check()?;
    if raw.is_null() {
        return Err(EmbreeError::Runtime("rtcNewScene returned null".into()));
    }
    // SAFETY: `raw` is a live, uncommitted scene.
    unsafe {
        sys::rtcSetSceneBuildQuality(raw, quality);
        sys::rtcSetSceneFlags(raw, flags);
    }
    Ok(raw)
}

impl SceneBuilder {
    /// A scene for any rays: with a fast twin for the incoherent ones unless the device is
    /// watertight ([`Device::watertight`]).
    pub fn new(device: &Device, quality: BuildQuality) -> Result<SceneBuilder, EmbreeError> {
        SceneBuilder::with_twin(device, quality, !device.watertight)
    }

    /// A scene that only coherent rays query: the robust BVH alone, no twin to build.
    pub fn for_coherent_rays(device: &Device, quality: BuildQuality) -> Result<SceneBuilder, EmbreeError> {
        SceneBuilder::with_twin(device, quality, false)
    }

    fn with_twin(device: &Device, quality: BuildQuality, twin: bool) -> Result<SceneBuilder, EmbreeError> {
        let q = match quality {
            BuildQuality::Low => sys::RTC_BUILD_QUALITY_LOW,
            BuildQuality::Medium => sys::RTC_BUILD_QUALITY_MEDIUM,
            BuildQuality::High => sys::RTC_BUILD_QUALITY_HIGH,
        };
        let raw = new_scene(device, q, sys::RTC_SCENE_FLAG_ROBUST)?;
        let fast = match twin {
            false => None,
            true => match new_scene(device, q, sys::RTC_SCENE_FLAG_NONE) {
                Ok(fast) => Some(fast),
                Err(e) => {
                    // SAFETY: `raw` came from rtcNewScene and is released once, here.
                    unsafe { sys::rtcReleaseScene(raw) };
                    return Err(e);
                }
            },
        };
        Ok(SceneBuilder { device: device.clone(), raw, fast, triangles: 0, children: Vec::new(), filters: Vec::new() })
    }

    /// Adds a triangle mesh. Rejects empty meshes, non-finite vertices and out-of-range indices.
    pub fn add_triangles(&mut self, positions: &[Vec3], indices: &[[u32; 3]]) -> Result<GeomId, EmbreeError> {
        self.add_triangles_filtered(positions, indices, None)
    }

    /// [`SceneBuilder::add_triangles`] whose hits, for every ray (closest hits and occlusion),
    /// count only where `filter` keeps them.
    pub fn add_triangles_filtered(
        &mut self,
        positions: &[Vec3],
        indices: &[[u32; 3]],
        filter: Option<Arc<dyn HitFilter>>,
    ) -> Result<GeomId, EmbreeError> {
        if positions.is_empty() || indices.is_empty() {
            return Err(EmbreeError::InvalidGeometry("empty triangle mesh".into()));
        }
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(EmbreeError::InvalidGeometry(format!("vertex {i} is not finite: {}", positions[i])));
        }
        let n = positions.len() as u32;
        if let Some(t) = indices.iter().position(|tri| tri.iter().any(|&i| i >= n)) {
            return Err(EmbreeError::InvalidGeometry(format!(
                "triangle {t} indexes vertex {:?}, but the mesh has {n} vertices",
                indices[t]
            )));
        }
        // SAFETY: the device and scene are live; each buffer is allocated by Embree with exactly
        // the element count and stride we then write (Embree pads the allocation itself); a
        // filter's box lives in `filters`, then in the committed scene, as long as the geometry.
        unsafe {
            let geom = sys::rtcNewGeometry(self.device.inner.raw, sys::RTC_GEOMETRY_TYPE_TRIANGLE);
            let vb = sys::rtcSetNewGeometryBuffer(
                geom,
                sys::RTC_BUFFER_TYPE_VERTEX,
                0,
                sys::RTC_FORMAT_FLOAT3,
                12,
                positions.len(),
            ) as *mut [f32; 3];
            let ib = sys::rtcSetNewGeometryBuffer(
                geom,
                sys::RTC_BUFFER_TYPE_INDEX,
                0,
                sys::RTC_FORMAT_UINT3,
                12,
                indices.len(),
            ) as *mut [u32; 3];
            if vb.is_null() || ib.is_null() {
                sys::rtcReleaseGeometry(geom);
                self.device.inner.check()?;
                return Err(EmbreeError::Runtime("buffer allocation failed".into()));
            }
            for (i, p) in positions.iter().enumerate() {
                *vb.add(i) = p.to_array();
            }
            std::ptr::copy_nonoverlapping(indices.as_ptr(), ib, indices.len());
            if let Some(filter) = filter {
                // The box's address stays put when the box moves into `filters`.
                let boxed = Box::new(filter);
                sys::rtcSetGeometryUserData(geom, &*boxed as *const Arc<dyn HitFilter> as *mut c_void);
                sys::rtcSetGeometryIntersectFilterFunction(geom, Some(filter_hits));
                sys::rtcSetGeometryOccludedFilterFunction(geom, Some(filter_hits));
                self.filters.push(boxed);
            }
            self.triangles += indices.len();
            self.attach(geom)
        }
    }

    /// Adds spheres (Embree `SPHERE_POINT`), each as (centre, radius).
    pub fn add_spheres(&mut self, spheres: &[Vec4]) -> Result<GeomId, EmbreeError> {
        check_spheres(spheres)?;
        // SAFETY: as in `add_triangles`; FLOAT4 with stride 16 matches `[f32; 4]`.
        unsafe {
            let geom = sys::rtcNewGeometry(self.device.inner.raw, sys::RTC_GEOMETRY_TYPE_SPHERE_POINT);
            let vb = sys::rtcSetNewGeometryBuffer(
                geom,
                sys::RTC_BUFFER_TYPE_VERTEX,
                0,
                sys::RTC_FORMAT_FLOAT4,
                16,
                spheres.len(),
            ) as *mut [f32; 4];
            if vb.is_null() {
                sys::rtcReleaseGeometry(geom);
                self.device.inner.check()?;
                return Err(EmbreeError::Runtime("buffer allocation failed".into()));
            }
            for (i, s) in spheres.iter().enumerate() {
                *vb.add(i) = s.to_array();
            }
            self.attach(geom)
        }
    }

    /// Adds a single-level instance of a committed scene under an object-to-world transform.
    pub fn add_instance(&mut self, child: &Arc<Scene>, object_to_world: Affine3A) -> Result<GeomId, EmbreeError> {
        let cols = object_to_world.to_cols_array(); // 12 floats, column-major 3x4
        if cols.iter().any(|c| !c.is_finite()) {
            return Err(EmbreeError::InvalidGeometry("instance transform is not finite".into()));
        }
        // SAFETY: the child scene (and its twin) is committed and kept alive in `children` for
        // as long as this scene; the transform pointer is valid for 12 floats during the calls.
        unsafe {
            let instance = |scene: sys::RTCScene| {
                let geom = sys::rtcNewGeometry(self.device.inner.raw, sys::RTC_GEOMETRY_TYPE_INSTANCE);
                sys::rtcSetGeometryInstancedScene(geom, scene);
                sys::rtcSetGeometryTransform(
                    geom,
                    0,
                    sys::RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR,
                    cols.as_ptr() as *const c_void,
                );
                geom
            };
            // The twin instances the child's twin, where it has one.
            let geoms = (instance(child.raw), self.fast.map(|_| instance(child.fast.unwrap_or(child.raw))));
            self.children.push(child.clone());
            self.attach_each(geoms)
        }
    }

    /// Commits, attaches and releases our handle of a geometry; returns its id.
    ///
    /// # Safety
    /// `geom` must be a live geometry created on this builder's device.
    unsafe fn attach(&mut self, geom: sys::RTCGeometry) -> Result<GeomId, EmbreeError> {
        // SAFETY: guaranteed by the caller; the twin shares the geometry (Embree lets one
        // geometry be attached to several scenes).
        unsafe { self.attach_each((geom, self.fast.map(|_| geom))) }
    }

    /// Commits and attaches `geoms.0` to the robust scene and `geoms.1` to the twin (the same
    /// handle or another), releases our handles and returns the id, the same in both scenes.
    ///
    /// # Safety
    /// Both must be live geometries created on this builder's device.
    unsafe fn attach_each(
        &mut self,
        geoms: (sys::RTCGeometry, Option<sys::RTCGeometry>),
    ) -> Result<GeomId, EmbreeError> {
        // SAFETY: guaranteed by the caller; each scene holds its own reference after attaching.
        let (id, twin_id) = unsafe {
            sys::rtcCommitGeometry(geoms.0);
            let id = sys::rtcAttachGeometry(self.raw, geoms.0);
            let twin_id = match (self.fast, geoms.1) {
                (Some(fast), Some(g)) => {
                    if g != geoms.0 {
                        sys::rtcCommitGeometry(g);
                    }
                    let twin_id = sys::rtcAttachGeometry(fast, g);
                    if g != geoms.0 {
                        sys::rtcReleaseGeometry(g);
                    }
                    twin_id
                }
                _ => id,
            };
            sys::rtcReleaseGeometry(geoms.0);
            (id, twin_id)
        };
        self.device.inner.check()?;
        if id != twin_id {
            return Err(EmbreeError::Runtime(format!(
                "geometry ids {id} and {twin_id} differ between a scene and its twin"
            )));
        }
        Ok(id)
    }

    /// Builds the BVH. The returned scene is immutable.
    pub fn commit(mut self) -> Result<Scene, EmbreeError> {
        if self.triangles > FAST_TWIN_MAX_TRIANGLES {
            if let Some(fast) = self.fast.take() {
                // SAFETY: the twin came from rtcNewScene, is never committed and released once.
                unsafe { sys::rtcReleaseScene(fast) };
            }
        }
        // SAFETY: the scenes are live and no other thread can reach them yet.
        unsafe {
            sys::rtcCommitScene(self.raw);
            if let Some(fast) = self.fast {
                sys::rtcCommitScene(fast);
            }
        }
        self.device.inner.check()?;
        let me = std::mem::ManuallyDrop::new(self);
        // SAFETY: moving fields out of a ManuallyDrop that is never used or dropped again.
        let (device, children, filters) =
            unsafe { (std::ptr::read(&me.device), std::ptr::read(&me.children), std::ptr::read(&me.filters)) };
        Ok(Scene { device, raw: me.raw, fast: me.fast, _children: children, _filters: filters })
    }
}

impl Drop for SceneBuilder {
    fn drop(&mut self) {
        // SAFETY: the scenes were created by rtcNewScene and are released once.
        unsafe {
            sys::rtcReleaseScene(self.raw);
            if let Some(fast) = self.fast {
                sys::rtcReleaseScene(fast);
            }
        }
    }
}

/// A committed, immutable Embree scene.
pub struct Scene {
    device: Device,
    /// The BVH in Embree's robust mode.
    raw: sys::RTCScene,
    /// The same geometries without robust mode, for incoherent rays ([`Device::watertight`]).
    fast: Option<sys::RTCScene>,
    _children: Vec<Arc<Scene>>,
    /// Its geometries' hit filters (dropped after the scenes are released).
    #[allow(clippy::vec_box, reason = "Embree holds each box's address: the boxes must not move with the Vec")]
    _filters: Vec<Box<Arc<dyn HitFilter>>>,
}

// SAFETY: a committed scene is only read (rtcIntersect1/rtcOccluded1), which Embree allows from
// any number of threads at once.
unsafe impl Send for Scene {}
// SAFETY: as above.
unsafe impl Sync for Scene {}

impl Drop for Scene {
    fn drop(&mut self) {
        // SAFETY: the handles are owned by this value and released once.
        unsafe {
            sys::rtcReleaseScene(self.raw);
            if let Some(fast) = self.fast {
                sys::rtcReleaseScene(fast);
            }
        }
    }
}

fn to_rtc_ray(r: &Ray) -> sys::RTCRay {
    sys::RTCRay {
        org_x: r.origin.x,
        org_y: r.origin.y,
        org_z: r.origin.z,
        tnear: r.tnear,
        dir_x: r.direction.x,
        dir_y: r.direction.y,
        dir_z: r.direction.z,
        time: 0.0,
        tfar: r.tfar,
        mask: u32::MAX,
        id: 0,
        flags: 0,
    }
}

#[cfg(embree3)]
fn context(coherence: Coherence) -> sys::RTCIntersectContext {
    // Rust copy of the header's inline rtcInitIntersectContext.
    let flags = match coherence {
        Coherence::Coherent => sys::RTC_INTERSECT_CONTEXT_FLAG_COHERENT,
        Coherence::Incoherent => sys::RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT,
    };
    let mut ctx = sys::RTCIntersectContext { flags, filter: None, ..Default::default() };
    ctx.instID.iter_mut().for_each(|id| *id = INVALID_ID);
    ctx
}

#[cfg(embree4)]
fn query_flags(coherence: Coherence) -> sys::RTCRayQueryFlags {
    match coherence {
        Coherence::Coherent => sys::RTC_RAY_QUERY_FLAG_COHERENT,
        Coherence::Incoherent => sys::RTC_RAY_QUERY_FLAG_INCOHERENT,
    }
}

#[cfg(embree4)]
fn intersect_arguments(coherence: Coherence) -> sys::RTCIntersectArguments {
    // Rust copy of the header's inline rtcInitIntersectArguments.
    sys::RTCIntersectArguments {
        flags: query_flags(coherence),
        feature_mask: sys::RTC_FEATURE_FLAG_ALL,
        ..Default::default()
    }
}

#[cfg(embree4)]
fn occluded_arguments(coherence: Coherence) -> sys::RTCOccludedArguments {
    // Rust copy of the header's inline rtcInitOccludedArguments.
    sys::RTCOccludedArguments {
        flags: query_flags(coherence),
        feature_mask: sys::RTC_FEATURE_FLAG_ALL,
        ..Default::default()
    }
}

/// Writes ray `ray` into lane `i` of a ray packet's arrays (`RTCRay4`, `RTCRay8`).
macro_rules! set_lane {
    ($packet:expr, $i:expr, $ray:expr) => {{
        let (p, i, r) = (&mut $packet, $i, to_rtc_ray($ray));
        (p.org_x[i], p.org_y[i], p.org_z[i]) = (r.org_x, r.org_y, r.org_z);
        (p.dir_x[i], p.dir_y[i], p.dir_z[i]) = (r.dir_x, r.dir_y, r.dir_z);
        (p.tnear[i], p.tfar[i], p.mask[i]) = (r.tnear, r.tfar, r.mask);
    }};
}

/// An eight-ray packet's valid mask, 32-byte aligned as `rtcIntersect8`/`rtcOccluded8` require.
#[repr(C, align(32))]
struct Valid8([i32; 8]);

/// A sixteen-ray packet's valid mask, 64-byte aligned as `rtcIntersect16` requires.
#[repr(C, align(64))]
struct Valid16([i32; 16]);

/// Traces up to `$n` rays (`$rays[..$n]`) as one `$intersect` packet of type `$packet` (lanes
/// past the rays masked off by `$valid`) and evaluates to the packet as Embree left it.
macro_rules! trace_packet {
    ($scene:expr, $rays:expr, $coherence:expr, $n:literal, $valid:ident, $packet:ty, $intersect:path) => {{
        let (scene, rays, coherence): (&Scene, &[Ray], Coherence) = ($scene, $rays, $coherence);
        let mut packet = <$packet>::default();
        let mut valid = $valid([0; $n]);
        for (i, ray) in rays.iter().take($n).enumerate() {
            set_lane!(packet.ray, i, ray);
            valid.0[i] = -1;
        }
        packet.hit.geomID = [INVALID_ID; $n];
        packet.hit.instID.iter_mut().for_each(|level| *level = [INVALID_ID; $n]);
        #[cfg(embree3)]
        // SAFETY: the scene is committed; `$packet` and `$valid` are the call's own packet and
        // mask types (`trace8`, `trace16`), aligned as it requires (their `align`), initialised
        // and live for the call; the packet type has the installed header's layout (bindgen), so
        // Embree writes in bounds.
        unsafe {
            let mut ctx = context(coherence);
            $intersect(valid.0.as_ptr(), scene.traced_by(coherence), &mut ctx, &mut packet)
        };
        #[cfg(embree4)]
        // SAFETY: as above, with Embree 4's argument order.
        unsafe {
            let mut args = intersect_arguments(coherence);
            $intersect(valid.0.as_ptr(), scene.traced_by(coherence), &mut packet, &mut args)
        };
        packet
    }};
}

/// Lane `$i` of traced packet `$packet` as a [`Hit`] (`None`: a miss, or a lane at or past
/// `$len`, the rays traced).
macro_rules! packet_hit {
    ($packet:expr, $i:expr, $len:expr) => {{
        let (ray, hit, i) = (&$packet.ray, &$packet.hit, $i);
        (i < $len && hit.geomID[i] != INVALID_ID).then(|| {
            let inst = hit.instID[0][i];
            Hit {
                t: ray.tfar[i],
                u: hit.u[i],
                v: hit.v[i],
                ng: Vec3::new(hit.Ng_x[i], hit.Ng_y[i], hit.Ng_z[i]),
                geom: hit.geomID[i],
                prim: hit.primID[i],
                instance: (inst != INVALID_ID).then_some(inst),
            }
        })
    }};
}

impl Scene {
    /// The code path of the device the scene was built on.
    pub fn code_path(&self) -> CodePath {
        self.device.code_path()
    }

    /// The BVH that traces rays of `coherence`: coherent rays (camera rays, which come in
    /// regular patterns that may line up with a mesh's edges) always the robust one; incoherent
    /// rays (from surface points in sampled directions) the fast twin, where there is one.
    fn traced_by(&self, coherence: Coherence) -> sys::RTCScene {
        match (coherence, self.fast) {
            (Coherence::Incoherent, Some(fast)) => fast,
            _ => self.raw,
        }
    }

    /// Whether incoherent rays are traced without robust mode ([`Device::watertight`]).
    pub fn has_fast_twin(&self) -> bool {
        self.fast.is_some()
    }

    /// The closest hit in (tnear, tfar), if any (the robust BVH for coherent rays, the fast twin
    /// for incoherent ones where there is one).
    pub fn intersect(&self, ray: &Ray, coherence: Coherence) -> Option<Hit> {
        let mut rh = sys::RTCRayHit { ray: to_rtc_ray(ray), hit: sys::RTCHit::default() };
        rh.hit.geomID = INVALID_ID;
        rh.hit.instID.iter_mut().for_each(|id| *id = INVALID_ID);
        #[cfg(embree3)]
        // SAFETY: the scene is committed; `ctx` and `rh` are valid, initialised and live for the
        // call; `RTCRayHit` has the installed header's layout (bindgen), so Embree writes in bounds.
        unsafe {
            let mut ctx = context(coherence);
            sys::rtcIntersect1(self.traced_by(coherence), &mut ctx, &mut rh);
        }
        #[cfg(embree4)]
        // SAFETY: as above, with Embree 4's argument order.
        unsafe {
            let mut args = intersect_arguments(coherence);
            sys::rtcIntersect1(self.traced_by(coherence), &mut rh, &mut args);
        }
        if rh.hit.geomID == INVALID_ID {
            return None;
        }
        let inst = rh.hit.instID[0];
        Some(Hit {
            t: rh.ray.tfar,
            u: rh.hit.u,
            v: rh.hit.v,
            ng: Vec3::new(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z),
            geom: rh.hit.geomID,
            prim: rh.hit.primID,
            instance: (inst != INVALID_ID).then_some(inst),
        })
    }

    /// The benchmark's baseline: traces `rays` with bare `rtcIntersect1` calls (one context,
    /// the ray-hit structure filled in place, no [`Hit`] made) and counts the hits, so the bench
    /// can put [`Scene::intersect`] next to raw Embree on the same rays.
    pub fn count_hits_raw(&self, rays: &[Ray], coherence: Coherence) -> u64 {
        let mut hits = 0;
        #[cfg(embree3)]
        let mut ctx = context(coherence);
        #[cfg(embree4)]
        let mut args = intersect_arguments(coherence);
        for ray in rays {
            let mut rh = sys::RTCRayHit { ray: to_rtc_ray(ray), hit: sys::RTCHit::default() };
            rh.hit.geomID = INVALID_ID;
            #[cfg(embree3)]
            // SAFETY: as in `intersect`: committed scene, valid and live `ctx` and `rh`.
            unsafe {
                sys::rtcIntersect1(self.traced_by(coherence), &mut ctx, &mut rh)
            };
            #[cfg(embree4)]
            // SAFETY: as in `intersect`, with Embree 4's argument order.
            unsafe {
                sys::rtcIntersect1(self.traced_by(coherence), &mut rh, &mut args)
            };
            hits += (rh.hit.geomID != INVALID_ID) as u64;
        }
        hits
    }

    /// Up to eight rays (`rays[..8]`) as one `rtcIntersect8` packet, unused lanes masked off:
    /// the packet as Embree left it.
    fn trace8(&self, rays: &[Ray], coherence: Coherence) -> sys::RTCRayHit8 {
        trace_packet!(self, rays, coherence, 8, Valid8, sys::RTCRayHit8, sys::rtcIntersect8)
    }

    /// Up to sixteen rays (`rays[..16]`) as one `rtcIntersect16` packet, unused lanes masked
    /// off: the packet as Embree left it.
    fn trace16(&self, rays: &[Ray], coherence: Coherence) -> sys::RTCRayHit16 {
        trace_packet!(self, rays, coherence, 16, Valid16, sys::RTCRayHit16, sys::rtcIntersect16)
    }

    /// [`Scene::intersect`] of up to eight rays (`rays[..8]`) as one `rtcIntersect8` packet:
    /// lane i answers `rays[i]` (lanes past the rays are `None`). Rays that leave one pixel
    /// together share the packet's traversal.
    pub fn intersect8(&self, rays: &[Ray], coherence: Coherence) -> [Option<Hit>; 8] {
        let packet = self.trace8(rays, coherence);
        std::array::from_fn(|i| packet_hit!(packet, i, rays.len()))
    }

    /// [`Scene::intersect`] of up to sixteen rays (`rays[..16]`) as one `rtcIntersect16`
    /// packet: lane i answers `rays[i]` (lanes past the rays are `None`). Rays that leave one
    /// point together (a record's gather) share the packet's traversal; on a code path
    /// narrower than sixteen lanes Embree splits the packet itself.
    pub fn intersect16(&self, rays: &[Ray], coherence: Coherence) -> [Option<Hit>; 16] {
        let packet = self.trace16(rays, coherence);
        std::array::from_fn(|i| packet_hit!(packet, i, rays.len()))
    }

    /// [`Scene::occluded`] of up to eight rays (`rays[..8]`) as one `rtcOccluded8` packet: lane
    /// i answers `rays[i]` (lanes past the rays are `false`).
    pub fn occluded8(&self, rays: &[Ray], coherence: Coherence) -> [bool; 8] {
        let packet = self.occlude8(rays, coherence);
        std::array::from_fn(|i| i < rays.len() && packet.tfar[i] == f32::NEG_INFINITY)
    }

    /// The benchmark's packet baseline: traces `rays` as bare packets of `lanes` consecutive
    /// rays (8: `rtcIntersect8`, else 16: `rtcIntersect16`) and returns each ray's hit
    /// distance, `None` for a miss: Embree's own packet speed on the rays that
    /// [`Scene::count_hits_raw`] traces one by one.
    pub fn hit_distances_raw(&self, rays: &[Ray], lanes: usize, coherence: Coherence) -> Vec<Option<f32>> {
        /// Lane i's hit distance of a traced packet.
        macro_rules! distances {
            ($packet:expr, $len:expr) => {{
                let packet = $packet;
                (0..$len).map(move |i| (packet.hit.geomID[i] != INVALID_ID).then_some(packet.ray.tfar[i]))
            }};
        }
        let mut out = Vec::with_capacity(rays.len());
        match lanes {
            8 => rays.chunks(8).for_each(|g| out.extend(distances!(self.trace8(g, coherence), g.len()))),
            _ => rays.chunks(16).for_each(|g| out.extend(distances!(self.trace16(g, coherence), g.len()))),
        }
        out
    }

    /// The benchmark's packet baseline for shadow rays: `rays` as bare `rtcOccluded8` packets
    /// of eight consecutive rays; returns how many are blocked.
    pub fn count_occluded_raw8(&self, rays: &[Ray], coherence: Coherence) -> u64 {
        let mut blocked = 0;
        for group in rays.chunks(8) {
            let packet = self.occlude8(group, coherence);
            blocked += (0..group.len()).filter(|&i| packet.tfar[i] == f32::NEG_INFINITY).count() as u64;
        }
        blocked
    }

    /// Up to eight rays (`rays[..8]`) as one `rtcOccluded8` packet, unused lanes masked off:
    /// the packet as Embree left it (a blocked lane's tfar is −∞).
    fn occlude8(&self, rays: &[Ray], coherence: Coherence) -> sys::RTCRay8 {
        let mut packet = sys::RTCRay8::default();
        let mut valid = Valid8([0; 8]);
        for (i, ray) in rays.iter().take(8).enumerate() {
            set_lane!(packet, i, ray);
            valid.0[i] = -1;
        }
        #[cfg(embree3)]
        // SAFETY: the scene is committed; `valid` and `packet` are 32-byte aligned (their types'
        // `align(32)`), initialised and live for the call; `RTCRay8` has the installed header's
        // layout.
        unsafe {
            let mut ctx = context(coherence);
            sys::rtcOccluded8(valid.0.as_ptr(), self.traced_by(coherence), &mut ctx, &mut packet)
        };
        #[cfg(embree4)]
        // SAFETY: as above, with Embree 4's argument order.
        unsafe {
            let mut args = occluded_arguments(coherence);
            sys::rtcOccluded8(valid.0.as_ptr(), self.traced_by(coherence), &mut packet, &mut args)
        };
        packet
    }

    /// Whether anything lies on the ray in (tnear, tfar).
    pub fn occluded(&self, ray: &Ray, coherence: Coherence) -> bool {
        let mut r = to_rtc_ray(ray);
        #[cfg(embree3)]
        // SAFETY: the scene is committed; `ctx` and `r` are valid and live for the call.
        unsafe {
            let mut ctx = context(coherence);
            sys::rtcOccluded1(self.traced_by(coherence), &mut ctx, &mut r);
        }
        #[cfg(embree4)]
        // SAFETY: as above, with Embree 4's argument order.
        unsafe {
            let mut args = occluded_arguments(coherence);
            sys::rtcOccluded1(self.traced_by(coherence), &mut r, &mut args);
        }
        r.tfar == f32::NEG_INFINITY
    }

    /// [`Scene::occluded`] for four rays as one packet (`rtcOccluded4`): rays that share an
    /// origin and aim at one light traverse the BVH together. Lane i answers `rays[i]`; a
    /// `None` lane is not traced and answers false.
    pub fn occluded4(&self, rays: &[Option<Ray>; 4], coherence: Coherence) -> [bool; 4] {
        /// The packet's valid mask, 16-byte aligned as `rtcOccluded4` requires.
        #[repr(C, align(16))]
        struct Valid([i32; 4]);
        let mut packet = sys::RTCRay4::default();
        let mut valid = Valid([0; 4]);
        for (i, ray) in rays.iter().enumerate() {
            let Some(ray) = ray else { continue };
            set_lane!(packet, i, ray);
            valid.0[i] = -1;
        }
        #[cfg(embree3)]
        // SAFETY: the scene is committed; `valid` and `packet` are 16-byte aligned (their types'
        // `align(16)`), initialised and live for the call; `RTCRay4` has the header's layout.
        unsafe {
            let mut ctx = context(coherence);
            sys::rtcOccluded4(valid.0.as_ptr(), self.traced_by(coherence), &mut ctx, &mut packet);
        }
        #[cfg(embree4)]
        // SAFETY: as above, with Embree 4's argument order.
        unsafe {
            let mut args = occluded_arguments(coherence);
            sys::rtcOccluded4(valid.0.as_ptr(), self.traced_by(coherence), &mut packet, &mut args);
        }
        std::array::from_fn(|i| valid.0[i] != 0 && packet.tfar[i] == f32::NEG_INFINITY)
    }

    /// The world-space bounding box (min, max) of everything in the scene.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut b = sys::RTCBounds::default();
        // SAFETY: the scene is committed; `b` is a valid, aligned RTCBounds.
        unsafe { sys::rtcGetSceneBounds(self.raw, &mut b) };
        (Vec3::new(b.lower_x, b.lower_y, b.lower_z), Vec3::new(b.upper_x, b.upper_y, b.upper_z))
    }

    /// The device this scene was built on.
    pub fn device(&self) -> &Device {
        &self.device
    }
}
