//! AprilTag families, the layout of their codes, and the 3-D corners of a tag.
//!
//! A family's layout (`apriltag_family_t` of the AprilTag 3 C library): a square grid of
//! `total_width` cells; the detector's quad is the square of `width_at_border` cells centred in
//! it (its corners are the tag corners [`tag_object_points`] names); data bit `i` sits at cell
//! `(bit_x[i], bit_y[i])` counted from that square's top-left cell (negative for the outer data
//! ring of the "standard"/"circle" layouts), and is the code's bit `nbits - 1 - i`. Classic
//! families (`reversed_border == false`) have a white ring, then a black border, around the
//! data; the newer ones (`reversed_border == true`) have a white ring inside a black one, data
//! on both sides. [`FamilyLayout::cells`] writes the grid exactly as the library's
//! `apriltag_to_image` does (the official PNGs of apriltag-imgs, one pixel per cell). The tables
//! themselves come from the C library (`kinesight_vision::apriltag::family_layout`).

use std::fmt;
use std::str::FromStr;

use nalgebra::Point3;

/// A tag family name that is not one of the known families.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown tag family {0:?} (known: 16h5, 25h9, 36h10, 36h11, circle21h7, circle49h12, \
     custom48h12, standard41h12, standard52h13)"
)]
pub struct UnknownFamilyError(pub String);

/// A family table or an id that does not fit it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TagLayoutError {
    /// An id past the family's codes.
    #[error("tag id {id} is not in {family} (ids 0..{codes})")]
    InvalidTagId {
        /// The family.
        family: TagFamily,
        /// The id asked for.
        id: u32,
        /// Its number of codes.
        codes: usize,
    },
    /// A table that does not describe a grid its bits fit in.
    #[error("tag family {family}: bad code table: {reason}")]
    Table {
        /// The family.
        family: TagFamily,
        /// What is wrong.
        reason: String,
    },
}

/// The AprilTag families. Not every backend has every family: [`TagFamily::Tag36h10`] is
/// detected by kornia-apriltag only (the AprilTag 3 C library has no tag36h10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TagFamily {
    /// tag16h5 (30 codes; many false positives, keep a strict hamming filter).
    Tag16h5,
    /// tag25h9 (35 codes).
    Tag25h9,
    /// tag36h10 (2320 codes; kornia only).
    Tag36h10,
    /// tag36h11 (587 codes), the recommended family and ViSP's default.
    Tag36h11,
    /// tagCircle21h7 (38 codes).
    TagCircle21h7,
    /// tagCircle49h12 (65535 codes).
    TagCircle49h12,
    /// tagCustom48h12 (42211 codes).
    TagCustom48h12,
    /// tagStandard41h12 (2115 codes).
    TagStandard41h12,
    /// tagStandard52h13 (48714 codes).
    TagStandard52h13,
}

impl TagFamily {
    /// Every family.
    pub const ALL: [TagFamily; 9] = [
        TagFamily::Tag16h5,
        TagFamily::Tag25h9,
        TagFamily::Tag36h10,
        TagFamily::Tag36h11,
        TagFamily::TagCircle21h7,
        TagFamily::TagCircle49h12,
        TagFamily::TagCustom48h12,
        TagFamily::TagStandard41h12,
        TagFamily::TagStandard52h13,
    ];

    /// The C library's name (`tag36h11`, `tagCircle21h7`, ...).
    pub fn name(self) -> &'static str {
        match self {
            TagFamily::Tag16h5 => "tag16h5",
            TagFamily::Tag25h9 => "tag25h9",
            TagFamily::Tag36h10 => "tag36h10",
            TagFamily::Tag36h11 => "tag36h11",
            TagFamily::TagCircle21h7 => "tagCircle21h7",
            TagFamily::TagCircle49h12 => "tagCircle49h12",
            TagFamily::TagCustom48h12 => "tagCustom48h12",
            TagFamily::TagStandard41h12 => "tagStandard41h12",
            TagFamily::TagStandard52h13 => "tagStandard52h13",
        }
    }

    /// The short name, `NNhM` (`36h11`, `21h7`, ...), as ViSP's file names and the CLI use it.
    pub fn short_name(self) -> &'static str {
        match self {
            TagFamily::Tag16h5 => "16h5",
            TagFamily::Tag25h9 => "25h9",
            TagFamily::Tag36h10 => "36h10",
            TagFamily::Tag36h11 => "36h11",
            TagFamily::TagCircle21h7 => "21h7",
            TagFamily::TagCircle49h12 => "49h12",
            TagFamily::TagCustom48h12 => "48h12",
            TagFamily::TagStandard41h12 => "41h12",
            TagFamily::TagStandard52h13 => "52h13",
        }
    }

    /// Number of data bits of a code.
    pub fn bits(self) -> usize {
        match self {
            TagFamily::Tag16h5 => 16,
            TagFamily::Tag25h9 => 25,
            TagFamily::Tag36h10 | TagFamily::Tag36h11 => 36,
            TagFamily::TagCircle21h7 => 21,
            TagFamily::TagCircle49h12 => 49,
            TagFamily::TagCustom48h12 => 48,
            TagFamily::TagStandard41h12 => 41,
            TagFamily::TagStandard52h13 => 52,
        }
    }

    /// Number of codes (ids `0..codes()`).
    pub fn codes(self) -> usize {
        match self {
            TagFamily::Tag16h5 => 30,
            TagFamily::Tag25h9 => 35,
            TagFamily::Tag36h10 => 2320,
            TagFamily::Tag36h11 => 587,
            TagFamily::TagCircle21h7 => 38,
            TagFamily::TagCircle49h12 => 65535,
            TagFamily::TagCustom48h12 => 42211,
            TagFamily::TagStandard41h12 => 2115,
            TagFamily::TagStandard52h13 => 48714,
        }
    }
}

impl fmt::Display for TagFamily {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for TagFamily {
    type Err = UnknownFamilyError;

    /// Parses `36h11`, `tag36h11`, `Tag36H11`, `circle21h7`, `tagCircle21h7`, `21h7`,
    /// `standard41h12`, `custom48h12`... (case-insensitive; the `tag`, `circle`, `standard` and
    /// `custom` prefixes are optional since the `NNhM` part is unique).
    fn from_str(s: &str) -> Result<Self, UnknownFamilyError> {
        let lower = s.trim().to_ascii_lowercase();
        let mut rest = lower.as_str();
        rest = rest.strip_prefix("tag").unwrap_or(rest);
        for prefix in ["circle", "standard", "custom"] {
            rest = rest.strip_prefix(prefix).unwrap_or(rest);
        }
        TagFamily::ALL
            .into_iter()
            .find(|f| f.short_name() == rest)
            .ok_or_else(|| UnknownFamilyError(s.to_string()))
    }
}

/// The corners of a tag of side `tag_size` (the outer black square) in the tag frame, in the
/// order of a detection's corners (the C library's and ViSP's, `vpDetectorAprilTag`; z not
/// aligned with the camera axis): `(-s/2, -s/2, 0)`, `(s/2, -s/2, 0)`, `(s/2, s/2, 0)`,
/// `(-s/2, s/2, 0)`. The tag's z axis points out of the printed face, towards the camera.
pub fn tag_object_points(tag_size: f64) -> [Point3<f64>; 4] {
    let h = 0.5 * tag_size;
    [
        Point3::new(-h, -h, 0.0),
        Point3::new(h, -h, 0.0),
        Point3::new(h, h, 0.0),
        Point3::new(-h, h, 0.0),
    ]
}

/// The layout and codes of one AprilTag family (the C library's `apriltag_family_t`; see the
/// module docs).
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
    pub fn cells(&self, id: u32) -> Result<Vec<u8>, TagLayoutError> {
        let code = *self.codes.get(id as usize).ok_or(TagLayoutError::InvalidTagId {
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

    /// Checks that the table describes a grid its bits fit in (tables may come from C: never
    /// index blindly).
    pub fn check(&self) -> Result<(), TagLayoutError> {
        let l = self;
        let bad = |reason: String| Err(TagLayoutError::Table { family: l.family, reason });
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
}
