//! Typed voxel grids: [`Volume<T>`] and the type-erased [`AnyVolume`] that loaders return.

use std::fmt;
use std::sync::{Arc, OnceLock};

use glam::{Mat3, Vec3};
use memmap2::Mmap;

use crate::error::{Result, VolumeError};
use crate::sample::{Sample, ScalarType, VoxelSlice};

/// Where a volume's samples live.
enum Storage<T> {
    /// Samples owned in memory.
    Owned(Vec<T>),
    /// Samples borrowed from a memory-mapped file: `len` samples from byte `offset`, which is
    /// aligned for `T` (checked when the volume is made).
    Mapped { map: Arc<Mmap>, offset: usize, len: usize },
    /// Samples owned by someone else (a Python array, say) and shared, not copied.
    Shared(Arc<dyn AsRef<[T]> + Send + Sync>),
}

impl<T: Sample> Clone for Storage<T> {
    fn clone(&self) -> Self {
        match self {
            Storage::Owned(v) => Storage::Owned(v.clone()),
            Storage::Mapped { map, offset, len } => {
                Storage::Mapped { map: Arc::clone(map), offset: *offset, len: *len }
            }
            Storage::Shared(s) => Storage::Shared(Arc::clone(s)),
        }
    }
}

/// A regular 3-D grid of samples.
///
/// Sample `(x, y, z)` is at index `x + nx * (y + ny * z)`: x varies fastest, then y, then z.
/// *Voxel coordinates* put sample `(x, y, z)` at the point `(x, y, z)`, so the grid covers
/// `[0, nx - 1] x [0, ny - 1] x [0, nz - 1]`. World (physical) coordinates are
/// `origin + direction * (p * spacing)`.
///
/// The samples are either owned or borrowed from a memory-mapped file ([`is_mapped`]):
/// big raw files are not copied into memory. Cloning a mapped volume shares the map.
///
/// [`is_mapped`]: Volume::is_mapped
pub struct Volume<T: Sample> {
    dims: [usize; 3],
    /// Distance between neighbouring samples along each axis, in world units (often mm).
    pub spacing: Vec3,
    /// World position of sample (0, 0, 0).
    pub origin: Vec3,
    /// Unit direction of each grid axis in world space (the columns); identity unless the
    /// file gives an orientation.
    pub direction: Mat3,
    storage: Storage<T>,
    range: OnceLock<(f32, f32)>,
}

impl<T: Sample> Clone for Volume<T> {
    fn clone(&self) -> Self {
        Volume {
            dims: self.dims,
            spacing: self.spacing,
            origin: self.origin,
            direction: self.direction,
            storage: self.storage.clone(),
            range: self.range.clone(),
        }
    }
}

impl<T: Sample> fmt::Debug for Volume<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Volume")
            .field("type", &T::TYPE)
            .field("dims", &self.dims)
            .field("spacing", &self.spacing)
            .field("origin", &self.origin)
            .field("mapped", &self.is_mapped())
            .finish()
    }
}

impl<T: Sample + PartialEq> PartialEq for Volume<T> {
    /// Equal when dims, geometry and samples are equal (however they are stored).
    fn eq(&self, other: &Self) -> bool {
        self.dims == other.dims
            && self.spacing == other.spacing
            && self.origin == other.origin
            && self.direction == other.direction
            && self.as_slice() == other.as_slice()
    }
}

/// Checks that every size is at least 1 and returns the sample count.
fn checked_count(dims: [usize; 3]) -> Result<usize> {
    if dims.contains(&0) {
        return Err(VolumeError::Invalid(format!(
            "volume dimensions {}x{}x{}: every size must be at least 1",
            dims[0], dims[1], dims[2]
        )));
    }
    dims.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d)).ok_or_else(|| {
        VolumeError::Invalid(format!("volume dimensions {}x{}x{} overflow", dims[0], dims[1], dims[2]))
    })
}

/// Splits a voxel coordinate into the two neighbouring sample indices and the weight of the
/// second, clamping to the grid.
#[inline]
fn axis_cell(p: f32, n: usize) -> (usize, usize, f32) {
    if n == 1 || p.is_nan() || p <= 0.0 {
        return (0, 1.min(n - 1), 0.0);
    }
    let last = (n - 1) as f32;
    if p >= last {
        return (n - 2, n - 1, 1.0);
    }
    let i = p as usize;
    (i, i + 1, p - i as f32)
}

impl<T: Sample> Volume<T> {
    /// A volume owning `samples`, with unit spacing, zero origin and identity direction.
    /// Fails when a size is 0 or `samples` does not hold exactly `nx * ny * nz` values.
    pub fn new(dims: [usize; 3], samples: Vec<T>) -> Result<Self> {
        let n = checked_count(dims)?;
        if samples.len() != n {
            return Err(VolumeError::Invalid(format!(
                "volume {}x{}x{} needs {n} samples but {} were given",
                dims[0],
                dims[1],
                dims[2],
                samples.len()
            )));
        }
        Ok(Self::from_storage(dims, Storage::Owned(samples)))
    }

    /// A volume whose sample `(x, y, z)` is `f(x, y, z)`. Panics when a size is 0.
    pub fn from_fn(dims: [usize; 3], mut f: impl FnMut(usize, usize, usize) -> T) -> Self {
        let n = checked_count(dims).expect("valid volume dimensions");
        let mut v = Vec::with_capacity(n);
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    v.push(f(x, y, z));
                }
            }
        }
        Self::from_storage(dims, Storage::Owned(v))
    }

    /// A volume borrowing its samples from `map` at byte `offset`, or `None` when the
    /// region is misaligned for `T` or too short. The caller has checked the byte order.
    pub(crate) fn from_map(dims: [usize; 3], map: Arc<Mmap>, offset: usize) -> Option<Self> {
        let len = checked_count(dims).ok()?;
        let bytes = len.checked_mul(size_of::<T>())?;
        let region = map.get(offset..offset.checked_add(bytes)?)?;
        bytemuck::try_cast_slice::<u8, T>(region).ok()?;
        Some(Self::from_storage(dims, Storage::Mapped { map, offset, len }))
    }

    /// A volume sharing samples that something else owns (a numpy array in the Python
    /// bindings), without copying them. Fails as [`Volume::new`] does when the count is wrong.
    pub fn from_shared(dims: [usize; 3], samples: Arc<dyn AsRef<[T]> + Send + Sync>) -> Result<Self> {
        let n = checked_count(dims)?;
        let len = (*samples).as_ref().len();
        if len != n {
            return Err(VolumeError::Invalid(format!(
                "volume {}x{}x{} needs {n} samples but {len} were given",
                dims[0], dims[1], dims[2]
            )));
        }
        Ok(Self::from_storage(dims, Storage::Shared(samples)))
    }

    fn from_storage(dims: [usize; 3], storage: Storage<T>) -> Self {
        Volume {
            dims,
            spacing: Vec3::ONE,
            origin: Vec3::ZERO,
            direction: Mat3::IDENTITY,
            storage,
            range: OnceLock::new(),
        }
    }

    /// Sets the spacing (builder style).
    pub fn with_spacing(mut self, spacing: Vec3) -> Self {
        self.spacing = spacing;
        self
    }

    /// Sets the origin (builder style).
    pub fn with_origin(mut self, origin: Vec3) -> Self {
        self.origin = origin;
        self
    }

    /// Sets the axis directions (builder style).
    pub fn with_direction(mut self, direction: Mat3) -> Self {
        self.direction = direction;
        self
    }

    /// Copies spacing, origin and direction from another volume.
    pub fn with_geometry_of<U: Sample>(self, other: &Volume<U>) -> Self {
        self.with_spacing(other.spacing).with_origin(other.origin).with_direction(other.direction)
    }

    /// Samples along x, y and z.
    #[inline]
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Number of samples.
    #[inline]
    pub fn voxel_count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    pub fn scalar_type(&self) -> ScalarType {
        T::TYPE
    }

    /// All samples, x fastest.
    #[inline]
    pub fn as_slice(&self) -> &[T] {
        match &self.storage {
            Storage::Owned(v) => v,
            Storage::Mapped { map, offset, len } => {
                bytemuck::cast_slice(&map[*offset..*offset + *len * size_of::<T>()])
            }
            Storage::Shared(s) => (**s).as_ref(),
        }
    }

    /// The samples as a [`VoxelSlice`].
    pub fn voxels(&self) -> VoxelSlice<'_> {
        T::voxels(self.as_slice())
    }

    /// True when the samples are borrowed from a memory-mapped file.
    pub fn is_mapped(&self) -> bool {
        matches!(self.storage, Storage::Mapped { .. })
    }

    /// Bytes of samples held in this process's heap (0 for a mapped or shared volume).
    pub fn heap_bytes(&self) -> usize {
        match &self.storage {
            Storage::Owned(v) => v.len() * size_of::<T>(),
            Storage::Mapped { .. } | Storage::Shared(_) => 0,
        }
    }

    /// Bytes of samples, wherever they are.
    pub fn data_bytes(&self) -> usize {
        self.voxel_count() * size_of::<T>()
    }

    /// The same volume with owned samples (copies a mapped or shared one).
    pub fn into_owned(self) -> Self {
        match self.storage {
            Storage::Owned(_) => self,
            Storage::Mapped { .. } | Storage::Shared(_) => {
                let v = self.as_slice().to_vec();
                Volume { storage: Storage::Owned(v), ..self }
            }
        }
    }

    /// Mutable samples (copies a mapped or shared volume into memory first). Clears the
    /// cached value range.
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        if !matches!(self.storage, Storage::Owned(_)) {
            let v = self.as_slice().to_vec();
            self.storage = Storage::Owned(v);
        }
        self.range = OnceLock::new();
        match &mut self.storage {
            Storage::Owned(v) => v,
            Storage::Mapped { .. } | Storage::Shared(_) => unreachable!("copied above"),
        }
    }

    /// Index of sample `(x, y, z)` in [`as_slice`](Self::as_slice).
    #[inline]
    pub fn index(&self, x: usize, y: usize, z: usize) -> usize {
        x + self.dims[0] * (y + self.dims[1] * z)
    }

    /// Sample `(x, y, z)`. Panics when out of range.
    #[inline]
    pub fn get(&self, x: usize, y: usize, z: usize) -> T {
        assert!(
            x < self.dims[0] && y < self.dims[1] && z < self.dims[2],
            "sample ({x}, {y}, {z}) outside a {:?} volume",
            self.dims
        );
        self.as_slice()[self.index(x, y, z)]
    }

    /// Sample `(x, y, z)` as a float. Panics when out of range.
    #[inline]
    pub fn get_f32(&self, x: usize, y: usize, z: usize) -> f32 {
        self.get(x, y, z).to_f32()
    }

    /// Trilinear interpolation at `p` in voxel coordinates; points outside the grid are
    /// clamped to its border (and a NaN coordinate counts as 0).
    pub fn sample_trilinear(&self, p: Vec3) -> f32 {
        let s = self.as_slice();
        let [nx, ny, _] = self.dims;
        let (x0, x1, tx) = axis_cell(p.x, self.dims[0]);
        let (y0, y1, ty) = axis_cell(p.y, self.dims[1]);
        let (z0, z1, tz) = axis_cell(p.z, self.dims[2]);
        let at = |x: usize, y: usize, z: usize| s[x + nx * (y + ny * z)].to_f32();
        let lerp = |a: f32, b: f32, t: f32| a + t * (b - a);
        let c00 = lerp(at(x0, y0, z0), at(x1, y0, z0), tx);
        let c10 = lerp(at(x0, y1, z0), at(x1, y1, z0), tx);
        let c01 = lerp(at(x0, y0, z1), at(x1, y0, z1), tx);
        let c11 = lerp(at(x0, y1, z1), at(x1, y1, z1), tx);
        lerp(lerp(c00, c10, ty), lerp(c01, c11, ty), tz)
    }

    /// The gradient at sample `(x, y, z)` by central differences (one-sided at the borders,
    /// 0 along an axis of one sample), in value units per voxel.
    pub fn gradient_at(&self, x: usize, y: usize, z: usize) -> Vec3 {
        let s = self.as_slice();
        let [nx, ny, nz] = self.dims;
        let at = |x: usize, y: usize, z: usize| s[x + nx * (y + ny * z)].to_f32();
        let diff = |i: usize, n: usize, f: &dyn Fn(usize) -> f32| -> f32 {
            if n == 1 {
                0.0
            } else if i == 0 {
                f(1) - f(0)
            } else if i == n - 1 {
                f(n - 1) - f(n - 2)
            } else {
                0.5 * (f(i + 1) - f(i - 1))
            }
        };
        Vec3::new(diff(x, nx, &|i| at(i, y, z)), diff(y, ny, &|j| at(x, j, z)), diff(z, nz, &|k| at(x, y, k)))
    }

    /// The gradient at `p` (voxel coordinates, clamped like
    /// [`sample_trilinear`](Self::sample_trilinear)): central differences at the eight
    /// surrounding samples, trilinearly interpolated. In value units per voxel; exact for a
    /// linear field. Divide by [`spacing`](Self::spacing) for world units along each axis
    /// ([`gradient_world`](Self::gradient_world)).
    pub fn gradient(&self, p: Vec3) -> Vec3 {
        let (x0, x1, tx) = axis_cell(p.x, self.dims[0]);
        let (y0, y1, ty) = axis_cell(p.y, self.dims[1]);
        let (z0, z1, tz) = axis_cell(p.z, self.dims[2]);
        let g = |x, y, z| self.gradient_at(x, y, z);
        let c00 = g(x0, y0, z0).lerp(g(x1, y0, z0), tx);
        let c10 = g(x0, y1, z0).lerp(g(x1, y1, z0), tx);
        let c01 = g(x0, y0, z1).lerp(g(x1, y0, z1), tx);
        let c11 = g(x0, y1, z1).lerp(g(x1, y1, z1), tx);
        c00.lerp(c10, ty).lerp(c01.lerp(c11, ty), tz)
    }

    /// [`gradient`](Self::gradient) in value units per world unit, in world axes.
    pub fn gradient_world(&self, p: Vec3) -> Vec3 {
        self.direction * (self.gradient(p) / self.spacing)
    }

    /// Smallest and largest sample as floats, NaN ignored (computed once and cached; NaN, NaN
    /// when every sample is NaN).
    pub fn value_range(&self) -> (f32, f32) {
        *self.range.get_or_init(|| {
            let mut it = self.as_slice().iter().map(|v| v.to_f32()).filter(|v| !v.is_nan());
            match it.next() {
                None => (f32::NAN, f32::NAN),
                Some(first) => it.fold((first, first), |(lo, hi), v| (lo.min(v), hi.max(v))),
            }
        })
    }

    /// World position of a point in voxel coordinates.
    pub fn voxel_to_world(&self, p: Vec3) -> Vec3 {
        self.origin + self.direction * (p * self.spacing)
    }

    /// Voxel coordinates of a world position (the inverse of
    /// [`voxel_to_world`](Self::voxel_to_world)).
    pub fn world_to_voxel(&self, w: Vec3) -> Vec3 {
        (self.direction.inverse() * (w - self.origin)) / self.spacing
    }

    /// Physical size of the grid along each axis: `(dims - 1) * spacing`.
    pub fn extent(&self) -> Vec3 {
        let d = Vec3::new(self.dims[0] as f32, self.dims[1] as f32, self.dims[2] as f32);
        (d - Vec3::ONE) * self.spacing
    }

    /// A volume of the same geometry whose samples are `f` of these.
    pub fn map<U: Sample>(&self, mut f: impl FnMut(T) -> U) -> Volume<U> {
        let v = self.as_slice().iter().map(|&s| f(s)).collect();
        Volume::from_storage(self.dims, Storage::Owned(v)).with_geometry_of(self)
    }

    /// The samples converted to `f32`.
    pub fn to_f32(&self) -> Volume<f32> {
        self.map(Sample::to_f32)
    }

    /// Wraps this volume in an [`AnyVolume`].
    pub fn into_any(self) -> AnyVolume {
        T::into_any(self)
    }
}

/// A volume of any supported sample type: what the loaders return.
#[derive(Clone, Debug, PartialEq)]
pub enum AnyVolume {
    U8(Volume<u8>),
    U16(Volume<u16>),
    I16(Volume<i16>),
    F32(Volume<f32>),
}

macro_rules! each {
    ($self:expr, $v:ident => $body:expr) => {
        match $self {
            AnyVolume::U8($v) => $body,
            AnyVolume::U16($v) => $body,
            AnyVolume::I16($v) => $body,
            AnyVolume::F32($v) => $body,
        }
    };
}

impl AnyVolume {
    pub fn scalar_type(&self) -> ScalarType {
        each!(self, v => v.scalar_type())
    }
    pub fn dims(&self) -> [usize; 3] {
        each!(self, v => v.dims())
    }
    pub fn voxel_count(&self) -> usize {
        each!(self, v => v.voxel_count())
    }
    pub fn spacing(&self) -> Vec3 {
        each!(self, v => v.spacing)
    }
    pub fn origin(&self) -> Vec3 {
        each!(self, v => v.origin)
    }
    pub fn direction(&self) -> Mat3 {
        each!(self, v => v.direction)
    }
    /// Sets spacing, origin and direction.
    pub fn set_geometry(&mut self, spacing: Vec3, origin: Vec3, direction: Mat3) {
        each!(self, v => {
            v.spacing = spacing;
            v.origin = origin;
            v.direction = direction;
        })
    }
    pub fn value_range(&self) -> (f32, f32) {
        each!(self, v => v.value_range())
    }
    pub fn get_f32(&self, x: usize, y: usize, z: usize) -> f32 {
        each!(self, v => v.get_f32(x, y, z))
    }
    pub fn sample_trilinear(&self, p: Vec3) -> f32 {
        each!(self, v => v.sample_trilinear(p))
    }
    pub fn gradient(&self, p: Vec3) -> Vec3 {
        each!(self, v => v.gradient(p))
    }
    pub fn is_mapped(&self) -> bool {
        each!(self, v => v.is_mapped())
    }
    pub fn heap_bytes(&self) -> usize {
        each!(self, v => v.heap_bytes())
    }
    pub fn data_bytes(&self) -> usize {
        each!(self, v => v.data_bytes())
    }
    pub fn voxels(&self) -> VoxelSlice<'_> {
        each!(self, v => v.voxels())
    }
    /// The samples converted to `f32` (a copy even when already `f32`).
    pub fn to_f32(&self) -> Volume<f32> {
        each!(self, v => v.to_f32())
    }
    pub fn as_u8(&self) -> Option<&Volume<u8>> {
        if let AnyVolume::U8(v) = self { Some(v) } else { None }
    }
    pub fn as_u16(&self) -> Option<&Volume<u16>> {
        if let AnyVolume::U16(v) = self { Some(v) } else { None }
    }
    pub fn as_i16(&self) -> Option<&Volume<i16>> {
        if let AnyVolume::I16(v) = self { Some(v) } else { None }
    }
    pub fn as_f32(&self) -> Option<&Volume<f32>> {
        if let AnyVolume::F32(v) = self { Some(v) } else { None }
    }
}

impl<T: Sample> From<Volume<T>> for AnyVolume {
    fn from(v: Volume<T>) -> Self {
        v.into_any()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn linear(dims: [usize; 3]) -> Volume<f32> {
        Volume::from_fn(dims, |x, y, z| 2.0 * x as f32 - 3.0 * y as f32 + 0.5 * z as f32 + 7.0)
    }

    #[test]
    fn new_checks_the_sample_count() {
        assert!(Volume::new([2, 2, 2], vec![0u8; 8]).is_ok());
        let e = Volume::new([2, 2, 2], vec![0u8; 7]).unwrap_err().to_string();
        assert!(e.contains("needs 8 samples but 7"), "{e}");
        assert!(Volume::<u8>::new([0, 2, 2], vec![]).is_err());
    }

    #[test]
    fn layout_is_x_fastest() {
        let v = Volume::from_fn([3, 4, 5], |x, y, z| (x + 10 * y + 100 * z) as u16);
        assert_eq!(v.as_slice()[1], 1);
        assert_eq!(v.as_slice()[3], 10);
        assert_eq!(v.as_slice()[12], 100);
        assert_eq!(v.get(2, 3, 4), 432);
    }

    #[test]
    fn trilinear_is_exact_on_a_linear_field_and_clamps() {
        let v = linear([5, 6, 7]);
        let f = |p: Vec3| 2.0 * p.x - 3.0 * p.y + 0.5 * p.z + 7.0;
        for p in [Vec3::new(0.25, 1.5, 2.75), Vec3::new(3.9, 4.01, 0.0), Vec3::new(4.0, 5.0, 6.0)] {
            assert!((v.sample_trilinear(p) - f(p)).abs() < 1e-4, "{p}");
        }
        let outside = Vec3::new(-3.0, 9.0, 2.5);
        assert!((v.sample_trilinear(outside) - f(Vec3::new(0.0, 5.0, 2.5))).abs() < 1e-4);
    }

    #[test]
    fn gradient_is_exact_on_a_linear_field_even_at_borders() {
        let v = linear([5, 6, 7]);
        for p in [Vec3::new(0.0, 0.0, 0.0), Vec3::new(2.3, 4.7, 5.5), Vec3::new(4.0, 5.0, 6.0)] {
            assert!((v.gradient(p) - Vec3::new(2.0, -3.0, 0.5)).length() < 1e-4, "{p}");
        }
        let w = v.clone().with_spacing(Vec3::new(2.0, 1.0, 0.5));
        assert!((w.gradient_world(Vec3::splat(1.0)) - Vec3::new(1.0, -3.0, 1.0)).length() < 1e-4);
    }

    #[test]
    fn single_sample_axes_are_handled() {
        let v = Volume::from_fn([3, 1, 1], |x, _, _| x as u8 * 10);
        assert_eq!(v.sample_trilinear(Vec3::new(1.5, 0.7, -2.0)), 15.0);
        assert_eq!(v.gradient(Vec3::new(1.5, 0.0, 0.0)), Vec3::new(10.0, 0.0, 0.0));
    }

    #[test]
    fn value_range_ignores_nan() {
        let v = Volume::new([3, 1, 1], vec![f32::NAN, -2.0, 5.0]).unwrap();
        assert_eq!(v.value_range(), (-2.0, 5.0));
        let mut w = Volume::new([2, 1, 1], vec![1i16, 2]).unwrap();
        assert_eq!(w.value_range(), (1.0, 2.0));
        w.as_mut_slice()[0] = -9;
        assert_eq!(w.value_range(), (-9.0, 2.0));
    }

    #[test]
    fn world_and_voxel_coordinates_invert() {
        let v = linear([4, 4, 4])
            .with_spacing(Vec3::new(0.5, 2.0, 3.0))
            .with_origin(Vec3::new(1.0, -2.0, 5.0))
            .with_direction(Mat3::from_rotation_z(0.3));
        let p = Vec3::new(1.5, 2.0, 0.25);
        assert!((v.world_to_voxel(v.voxel_to_world(p)) - p).length() < 1e-5);
    }
}
