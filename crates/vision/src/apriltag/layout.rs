//! The code tables of the AprilTag families, read from the AprilTag 3 C library's family
//! structs (`apriltag-sys` 0.4, the library [`CTagDetector`](super::CTagDetector) detects with):
//! what a renderer draws and a printer prints ([`FamilyLayout::cells`]).

use std::sync::OnceLock;

use kinesight_stage::tag::{FamilyLayout, TagLayoutError};

use super::TagFamily;
use crate::Error;

/// The layout and codes of `family`, read once from the C library and cached. Errors for
/// [`TagFamily::Tag36h10`], which the C library's build lacks.
pub fn family_layout(family: TagFamily) -> Result<&'static FamilyLayout, Error> {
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
        TagFamily::Tag36h10 => {
            return Err(Error::UnsupportedFamily { family: family.name(), backend: "c" });
        }
    };
    if let Some(layout) = CACHE[slot].get() {
        return Ok(layout);
    }
    let layout = read_family(family)?;
    Ok(CACHE[slot].get_or_init(|| layout))
}

fn read_family(family: TagFamily) -> Result<FamilyLayout, Error> {
    let Some((create, destroy)) = super::c_backend::c_family(family) else {
        return Err(Error::UnsupportedFamily { family: family.name(), backend: "c" });
    };
    // SAFETY: the family constructors take no input and return an owned, fully initialised
    // struct (or null on allocation failure); it is read and destroyed here, not kept.
    let fam = unsafe { create() };
    if fam.is_null() {
        return Err(
            TagLayoutError::Table { family, reason: "the C constructor failed".into() }.into()
        );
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
    layout.check()?;
    Ok(layout)
}
