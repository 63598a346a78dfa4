//! AprilTag family code tables, read from the AprilTag 3 C library's family structs
//! (`apriltag-sys` 0.4, the library bundled with it, the one `kinesight-vision` detects with),
//! and the cell layout of one code.
//!
//! A family's layout (`apriltag_family_t`): a square grid of `total_width` cells; the detector's
//! quad is the square of `width_at_border` cells centred in it (its corners are the tag corners
//! [`kinesight_vision::pose::tag_object_points`] names); data bit `i` sits at cell
//! `(bit_x[i], bit_y[i])` counted from that square's top-left cell (negative for the outer data
//! ring of the "standard"/"circle" layouts), and is the code's bit `nbits - 1 - i`. Classic
//! families (`reversed_border == false`) have a white ring, then a black border, around the
//! data; the newer ones (`reversed_border == true`) have a white ring inside a black one, data
//! on both sides. [`FamilyLayout::cells`] writes the grid exactly as the library's
//! `apriltag_to_image` does (the official PNGs of apriltag-imgs, one pixel per cell).

use std::sync::OnceLock;

use apriltag_sys as sys;
use kinesight_vision::TagFamily;

use super::RenderError;

/// The layout and codes of one AprilTag family, copied from the C library.
#[derive(Debug, Clone, PartialEq)]
pub struct FamilyLayout {
    /// The family.
    pub family: TagFamily,
    /// The codes, one per id (`nbits` low bits used).
    pub codes: Vec<u64>,
    /// Data bits per code.
    pub nbits: usize,
    /// Cell column of each data bit, from the top-left cell of the `width_at_border` square.
    pub bit_x: Vec<i32>,
    /// Cell row of each data bit (rows grow downwards on the printed tag).
    pub bit_y: Vec<i32>,
    /// Side, in cells, of the square whose corners the detector reports.
    pub width_at_border: usize,
    /// Side, in cells, of the whole tag image.
    pub total_width: usize,
    /// Whether the border is white inside black (the "standard"/"circle"/"custom" layouts).
    pub reversed_border: bool,
}

impl FamilyLayout {
    /// The layout of `family`, read once from the C library and cached. Errors for
    /// [`TagFamily::Tag36h10`], which the C library's build lacks.
    pub fn get(family: TagFamily) -> Result<&'static FamilyLayout, RenderError> {
        static CACHE: [OnceLock<FamilyLayout>; 8] = [const { OnceLock::new() }; 8];
        let slot = match family {
            TagFamily::Tag16h5 => 0,
            TagFamily::Tag25h9 => 1,
            TagFamily::Tag36h11 => 2,
            TagFamily::TagCircle21h7 => 3,
            TagFamily::TagCircle49h12 => 4,
            TagFamily::TagCustom48h12 => 5,
            TagFamily::TagStandard41h12 => 6,
            TagFamily::TagStandard52h13 => 7,
            TagFamily::Tag36h10 => return Err(RenderError::UnsupportedFamily(family)),
        };
        if let Some(layout) = CACHE[slot].get() {
            return Ok(layout);
        }
        let layout = read_family(family)?;
        Ok(CACHE[slot].get_or_init(|| layout))
    }

    /// Number of ids.
    pub fn ncodes(&self) -> usize {
        self.codes.len()
    }

    /// First cell (row and column) of the `width_at_border` square in the full grid.
    pub fn border_start(&self) -> usize {
        (self.total_width - self.width_at_border) / 2
    }

    /// The `total_width x total_width` cells of tag `id`, row-major, 0 (black) or 255 (white),
    /// top row first as printed: `apriltag_to_image` of the C library, line by line. Errors for
    /// an id out of range.
    pub fn cells(&self, id: u32) -> Result<Vec<u8>, RenderError> {
        let code = *self.codes.get(id as usize).ok_or(RenderError::InvalidTagId {
            family: self.family,
            id,
            codes: self.codes.len(),
        })?;
        let tw = self.total_width;
        let mut im = vec![0u8; tw * tw];
        // The 1-cell white ring (`white_border_width` cells on a side).
        let wbw = self.width_at_border + if self.reversed_border { 0 } else { 2 };
        let wbs = (tw - wbw) / 2;
        for i in 0..wbw - 1 {
            im[wbs * tw + wbs + i] = 255;
            im[(wbs + i) * tw + tw - 1 - wbs] = 255;
            im[(tw - 1 - wbs) * tw + wbs + i + 1] = 255;
            im[(wbs + 1 + i) * tw + wbs] = 255;
        }
        let bs = self.border_start() as i32;
        for i in 0..self.nbits {
            if code & (1u64 << (self.nbits - i - 1)) != 0 {
                let (x, y) = (self.bit_x[i] + bs, self.bit_y[i] + bs);
                im[y as usize * tw + x as usize] = 255;
            }
        }
        Ok(im)
    }
}

type Create = unsafe extern "C" fn() -> *mut sys::apriltag_family_t;
type Destroy = unsafe extern "C" fn(*mut sys::apriltag_family_t);

fn read_family(family: TagFamily) -> Result<FamilyLayout, RenderError> {
    let (create, destroy): (Create, Destroy) = match family {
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
        TagFamily::Tag36h10 => return Err(RenderError::UnsupportedFamily(family)),
    };
    // SAFETY: the family constructors take no input and return an owned, fully initialised
    // struct (or null on allocation failure); it is read and destroyed here, not kept.
    let fam = unsafe { create() };
    if fam.is_null() {
        return Err(RenderError::FamilyTable { family, reason: "the C constructor failed".into() });
    }
    // SAFETY: `fam` is valid until `destroy`; its arrays hold `ncodes` and `nbits` entries.
    let layout = unsafe {
        let f = &*fam;
        let (nc, nb) = (f.ncodes as usize, f.nbits as usize);
        let codes = std::slice::from_raw_parts(f.codes, nc).to_vec();
        // bit_x/bit_y are uint32_t in C but hold negative cells (-2) for the outer data ring.
        let bit_x = std::slice::from_raw_parts(f.bit_x, nb).iter().map(|&v| v as i32).collect();
        let bit_y = std::slice::from_raw_parts(f.bit_y, nb).iter().map(|&v| v as i32).collect();
        let layout = FamilyLayout {
            family,
            codes,
            nbits: nb,
            bit_x,
            bit_y,
            width_at_border: f.width_at_border.max(0) as usize,
            total_width: f.total_width.max(0) as usize,
            reversed_border: f.reversed_border,
        };
        destroy(fam);
        layout
    };
    check(&layout)?;
    Ok(layout)
}

/// The table must describe a grid the cells fit in (it comes from C; never index blindly).
fn check(l: &FamilyLayout) -> Result<(), RenderError> {
    let bad = |reason: String| Err(RenderError::FamilyTable { family: l.family, reason });
    let (tw, wab) = (l.total_width, l.width_at_border);
    if wab < 2 || tw < wab || (tw - wab) % 2 != 0 || l.nbits == 0 || l.nbits > 64 {
        return bad(format!("total_width {tw}, width_at_border {wab}, nbits {}", l.nbits));
    }
    let bs = l.border_start() as i32;
    for i in 0..l.nbits {
        let (x, y) = (l.bit_x[i] + bs, l.bit_y[i] + bs);
        if !(0..tw as i32).contains(&x) || !(0..tw as i32).contains(&y) {
            return bad(format!("bit {i} at cell ({x}, {y}) outside the {tw}x{tw} grid"));
        }
    }
    Ok(())
}
