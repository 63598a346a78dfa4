//! The AprilTag 3 C library backend: AprilTag 3.4.5, bundled with `apriltag-sys` 0.4 and built
//! statically (`APRILTAG_SYS_METHOD=raw,static`), behind a small safe wrapper.
//!
//! (The `apriltag` crate 0.4 wraps `apriltag-sys` 0.3, i.e. AprilTag 3.2, whose corners differ
//! from the upstream test references by up to 0.14 px; 3.4.5 reproduces them.)

use std::ptr::NonNull;

use apriltag_sys as sys;
use nalgebra::Point2;

use super::{DetectorConfig, TagDetection, TagDetector, TagFamily, sort_detections, too_small};
use crate::{Backend, Error, GrayImage};

const BACKEND: &str = "c";

/// Row alignment of the C image buffers (the library's `DEFAULT_ALIGNMENT_U8`).
const ALIGNMENT: u32 = 96;

type FamilyDestroy = unsafe extern "C" fn(*mut sys::apriltag_family_t);

/// The AprilTag 3 C library detector.
///
/// Corners are converted to the project's pixel convention (`-0.5` in u and v) at this
/// boundary; their order is the library's own.
pub struct CTagDetector {
    detector: NonNull<sys::apriltag_detector_t>,
    /// The families added to the detector, with their destructors (freed after the detector).
    families: Vec<(NonNull<sys::apriltag_family_t>, TagFamily, FamilyDestroy)>,
    /// The library's image, reused while the size does not change.
    buffer: Option<NonNull<sys::image_u8_t>>,
    config: DetectorConfig,
}

// SAFETY: the detector, its families and the image are heap objects owned exclusively by this
// value; the C library keeps no thread-local or global mutable state (its worker pool belongs to
// the detector), so moving the owner to another thread is sound. It is not `Sync`: `detect`
// mutates the detector.
unsafe impl Send for CTagDetector {}

impl std::fmt::Debug for CTagDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CTagDetector").field("config", &self.config).finish_non_exhaustive()
    }
}

/// The C library's constructor and destructor of `family` (`None`: the build lacks it).
pub(super) fn c_family(
    family: TagFamily,
) -> Option<(unsafe extern "C" fn() -> *mut sys::apriltag_family_t, FamilyDestroy)> {
    Some(match family {
        TagFamily::Tag16h5 => (sys::tag16h5_create, sys::tag16h5_destroy),
        TagFamily::Tag25h9 => (sys::tag25h9_create, sys::tag25h9_destroy),
        TagFamily::Tag36h11 => (sys::tag36h11_create, sys::tag36h11_destroy),
        TagFamily::TagCircle21h7 => (sys::tagCircle21h7_create, sys::tagCircle21h7_destroy),
        TagFamily::TagCircle49h12 => (sys::tagCircle49h12_create, sys::tagCircle49h12_destroy),
        TagFamily::TagCustom48h12 => (sys::tagCustom48h12_create, sys::tagCustom48h12_destroy),
        TagFamily::TagStandard41h12 => {
            (sys::tagStandard41h12_create, sys::tagStandard41h12_destroy)
        }
        TagFamily::TagStandard52h13 => {
            (sys::tagStandard52h13_create, sys::tagStandard52h13_destroy)
        }
        TagFamily::Tag36h10 => return None,
    })
}

fn backend_err(reason: &str) -> Error {
    Error::Backend { backend: BACKEND, reason: reason.to_string() }
}

impl CTagDetector {
    /// A detector with these settings. Errors on an empty family list, a family the library
    /// build lacks (36h10), a setting out of range, or an allocation failure.
    pub fn new(config: DetectorConfig) -> Result<Self, Error> {
        config.validate_common(BACKEND)?;
        let mut families = config.families.clone();
        families.sort();
        families.dedup();
        if let Some(f) = families.iter().find(|f| c_family(**f).is_none()) {
            return Err(Error::UnsupportedFamily { family: f.name(), backend: BACKEND });
        }
        // SAFETY: plain constructor; null is checked.
        let td = NonNull::new(unsafe { sys::apriltag_detector_create() })
            .ok_or_else(|| backend_err("apriltag_detector_create failed"))?;
        let mut this = Self { detector: td, families: Vec::new(), buffer: None, config };
        for &family in &families {
            let Some((create, destroy)) = c_family(family) else { unreachable!("checked above") };
            // SAFETY: the family constructors allocate a fresh family (null checked).
            let fam = NonNull::new(unsafe { create() })
                .ok_or_else(|| backend_err("family allocation failed"))?;
            this.families.push((fam, family, destroy));
            // The library sizes its decoding hash table for every code within `bits` errors:
            // 3 ncodes (1 + n + n (n - 1)) entries of 16 bytes for 2 bits, gigabytes for the
            // families of more than 40 bits; they correct at most 1 bit.
            let cap = if family.bits() > 40 { 1 } else { 2 };
            let bits = this.config.max_hamming.min(cap) as i32;
            // SAFETY: `td` and `fam` are live; the detector keeps a pointer to the family, which
            // outlives it (families are destroyed after the detector in Drop).
            unsafe { sys::apriltag_detector_add_family_bits(td.as_ptr(), fam.as_ptr(), bits) };
            // SAFETY: `fam` is live; `impl_` is the decode table, null if its allocation failed.
            if unsafe { (*fam.as_ptr()).impl_.is_null() } {
                return Err(backend_err(&format!("cannot allocate the decode table of {family}")));
            }
        }
        // SAFETY: `td` is live and exclusively owned; these are plain settings fields.
        unsafe {
            let d = &mut *td.as_ptr();
            d.quad_decimate = this.config.decimation;
            d.quad_sigma = this.config.blur_sigma;
            d.nthreads = this.config.threads as i32;
            d.refine_edges = this.config.refine_edges;
            d.decode_sharpening = this.config.decode_sharpening;
            d.debug = false;
        }
        this.config.families = families;
        Ok(this)
    }

    /// The library image holding `image` (allocated on the first call and on size changes).
    fn fill_buffer(&mut self, image: &GrayImage) -> Result<NonNull<sys::image_u8_t>, Error> {
        let (w, h) = (image.width(), image.height());
        // SAFETY: a live image owned by self.
        let same = self.buffer.is_some_and(|b| unsafe {
            (*b.as_ptr()).width as usize == w && (*b.as_ptr()).height as usize == h
        });
        if !same {
            if let Some(b) = self.buffer.take() {
                // SAFETY: created by image_u8_create_alignment, not used afterwards.
                unsafe { sys::image_u8_destroy(b.as_ptr()) };
            }
            let (cw, ch) = (u32::try_from(w), u32::try_from(h));
            let (Ok(cw), Ok(ch)) = (cw, ch) else { return Err(backend_err("image too large")) };
            // SAFETY: plain constructor; null is checked.
            let b = NonNull::new(unsafe { sys::image_u8_create_alignment(cw, ch, ALIGNMENT) })
                .ok_or_else(|| backend_err("image allocation failed"))?;
            self.buffer = Some(b);
        }
        let Some(b) = self.buffer else { unreachable!("set above") };
        // SAFETY: the buffer holds `height` rows of `stride >= width` bytes.
        unsafe {
            let im = &*b.as_ptr();
            let stride = im.stride as usize;
            let dst = std::slice::from_raw_parts_mut(im.buf, stride * h);
            for v in 0..h {
                dst[v * stride..v * stride + w].copy_from_slice(image.row(v));
            }
        }
        Ok(b)
    }

    fn family_of(&self, fam: *const sys::apriltag_family_t) -> Option<TagFamily> {
        self.families.iter().find(|(p, _, _)| std::ptr::eq(p.as_ptr(), fam)).map(|(_, f, _)| *f)
    }
}

impl TagDetector for CTagDetector {
    fn detect(&mut self, image: &GrayImage) -> Result<Vec<TagDetection>, Error> {
        if too_small(image, self.config.decimation) {
            return Ok(Vec::new());
        }
        let im = self.fill_buffer(image)?;
        // SAFETY: detector and image are live; the returned array is owned here and freed
        // below with apriltag_detections_destroy.
        let za = unsafe { sys::apriltag_detector_detect(self.detector.as_ptr(), im.as_ptr()) };
        let Some(za) = NonNull::new(za) else { return Err(backend_err("detection failed")) };
        let mut out = Vec::new();
        // SAFETY: `za` is a zarray of `size` pointers to detections (el_sz checked).
        unsafe {
            let arr = &*za.as_ptr();
            if arr.el_sz == std::mem::size_of::<*mut sys::apriltag_detection_t>() {
                let items = arr.data as *const *mut sys::apriltag_detection_t;
                for i in 0..arr.size.max(0) as usize {
                    let d = &**items.add(i);
                    let hamming = d.hamming.clamp(0, u8::MAX as i32) as u8;
                    if !self.config.keeps(hamming, d.decision_margin) {
                        continue;
                    }
                    let Some(family) = self.family_of(d.family) else { continue };
                    // C convention (pixel centres at +0.5) -> OpenCV convention.
                    out.push(TagDetection {
                        family,
                        id: d.id.max(0) as u32,
                        hamming,
                        decision_margin: d.decision_margin,
                        corners: d.p.map(|[x, y]| Point2::new(x - 0.5, y - 0.5)),
                        center: Point2::new(d.c[0] - 0.5, d.c[1] - 0.5),
                    });
                }
            }
            sys::apriltag_detections_destroy(za.as_ptr());
        }
        sort_detections(&mut out);
        Ok(out)
    }

    fn backend(&self) -> Backend {
        Backend::C
    }

    fn config(&self) -> &DetectorConfig {
        &self.config
    }
}

impl Drop for CTagDetector {
    fn drop(&mut self) {
        // SAFETY: each pointer is live and owned; the detector goes first since it refers to
        // the families (its destructor frees their decode tables).
        unsafe {
            if let Some(b) = self.buffer.take() {
                sys::image_u8_destroy(b.as_ptr());
            }
            sys::apriltag_detector_destroy(self.detector.as_ptr());
            for (fam, _, destroy) in self.families.drain(..) {
                destroy(fam.as_ptr());
            }
        }
    }
}

/// The leading fields of the C library's `pjpeg_t` (common/pjpeg.h).
#[repr(C)]
struct PJpeg {
    error: std::ffi::c_int,
    width: u32,
    height: u32,
    ncomponents: std::ffi::c_int,
    components: *mut std::ffi::c_void,
}

// The AprilTag library's own baseline JPEG decoder (common/pjpeg.c), compiled into the same
// static library; apriltag-sys has no bindings for it.
unsafe extern "C" {
    fn pjpeg_create_from_buffer(
        buf: *mut u8,
        buflen: std::ffi::c_int,
        flags: u32,
        error: *mut std::ffi::c_int,
    ) -> *mut PJpeg;
    fn pjpeg_destroy(pj: *mut PJpeg);
    fn pjpeg_to_u8_baseline(pj: *mut PJpeg) -> *mut sys::image_u8_t;
}

/// Decodes a baseline JPEG to its luma plane with the AprilTag library's own decoder (pjpeg),
/// which the upstream tests use: bit-identical input to the library's reference detections
/// (other decoders differ by one gray level on about 2% of the pixels, enough to move a corner
/// by 0.14 px). Progressive JPEGs are refused. Meant for trusted files: the C decoder asserts
/// (aborts) on some corrupt streams.
pub(crate) fn decode_jpeg_pjpeg(bytes: &[u8]) -> Result<GrayImage, String> {
    let len = std::ffi::c_int::try_from(bytes.len()).map_err(|_| "JPEG too large".to_string())?;
    let mut buf = bytes.to_vec();
    let mut error: std::ffi::c_int = 0;
    // SAFETY: `buf` is a live buffer of `len` bytes; the decoder copies what it needs.
    let pj = unsafe { pjpeg_create_from_buffer(buf.as_mut_ptr(), len, 0, &mut error) };
    let Some(pj) = NonNull::new(pj) else {
        return Err(format!("AprilTag JPEG decoder error {error} (not a baseline JPEG?)"));
    };
    // SAFETY: `pj` is a live decode; the image it returns is copied and freed.
    let result = unsafe {
        let p = &*pj.as_ptr();
        if p.ncomponents < 1 || p.error != 0 {
            Err(format!("AprilTag JPEG decoder error {}", p.error))
        } else {
            match NonNull::new(pjpeg_to_u8_baseline(pj.as_ptr())) {
                None => Err("AprilTag JPEG decoder: no image".to_string()),
                Some(im) => {
                    let i = &*im.as_ptr();
                    let (w, h, stride) = (i.width as usize, i.height as usize, i.stride as usize);
                    let src = std::slice::from_raw_parts(i.buf, stride * h);
                    let mut data = Vec::with_capacity(w * h);
                    for v in 0..h {
                        data.extend_from_slice(&src[v * stride..v * stride + w]);
                    }
                    sys::image_u8_destroy(im.as_ptr());
                    GrayImage::new(w, h, data).map_err(|e| e.to_string())
                }
            }
        }
    };
    // SAFETY: created above, not used afterwards.
    unsafe { pjpeg_destroy(pj.as_ptr()) };
    result
}
