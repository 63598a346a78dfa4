//! Tag families by name, a tag's corners and the cells of a hand-made layout.

use kinesight_stage::TagFamily;
use kinesight_stage::tag::{FamilyLayout, TagLayoutError, UnknownFamilyError, tag_object_points};

#[test]
fn family_names_parse() {
    for f in TagFamily::ALL {
        assert_eq!(f.name().parse::<TagFamily>().unwrap(), f);
        assert_eq!(f.short_name().parse::<TagFamily>().unwrap(), f);
        assert_eq!(f.to_string(), f.name());
    }
    assert_eq!("Tag36H11".parse::<TagFamily>().unwrap(), TagFamily::Tag36h11);
    assert_eq!("circle21h7".parse::<TagFamily>().unwrap(), TagFamily::TagCircle21h7);
    assert_eq!("36h12".parse::<TagFamily>(), Err(UnknownFamilyError("36h12".into())));
    assert!("".parse::<TagFamily>().is_err());
}

#[test]
fn tag_corners_follow_the_detector_order() {
    let p = tag_object_points(0.2);
    // counter-clockwise seen from +z, starting at (-s/2, -s/2): the signed area is +s^2
    let area: f64 = (0..4).map(|k| p[k].x * p[(k + 1) % 4].y - p[(k + 1) % 4].x * p[k].y).sum();
    assert!((0.5 * area - 0.04).abs() < 1e-15);
    assert_eq!((p[0].x, p[0].y, p[0].z), (-0.1, -0.1, 0.0));
    assert_eq!((p[2].x, p[2].y), (0.1, 0.1));
}

/// A 2-bit family on a 4x4 grid: the 2x2 square at the border holds the bits, the ring around
/// it is white (a classic layout).
fn toy() -> FamilyLayout {
    FamilyLayout {
        family: TagFamily::Tag16h5,
        codes: vec![0b10, 0b01],
        nbits: 2,
        bit_x: vec![0, 1],
        bit_y: vec![0, 1],
        width_at_border: 2,
        total_width: 4,
        reversed_border: false,
    }
}

#[test]
fn cells_place_the_code_bits_and_the_white_ring() {
    let l = toy();
    l.check().unwrap();
    // bit 0 (the code's bit 1) at cell (0, 0) of the 2x2 square, which starts at (1, 1)
    let c = l.cells(0).unwrap();
    let ring = [0, 1, 2, 3, 4, 7, 8, 11, 12, 13, 14, 15];
    for k in ring {
        assert_eq!(c[k], 255, "ring cell {k}");
    }
    assert_eq!((c[5], c[6], c[9], c[10]), (255, 0, 0, 0));
    let c = l.cells(1).unwrap();
    assert_eq!((c[5], c[6], c[9], c[10]), (0, 0, 0, 255));
    assert_eq!(
        l.cells(2),
        Err(TagLayoutError::InvalidTagId { family: TagFamily::Tag16h5, id: 2, codes: 2 })
    );
}

#[test]
fn a_table_whose_bits_leave_the_grid_is_refused() {
    let mut l = toy();
    l.bit_x[1] = 5;
    assert!(matches!(l.check(), Err(TagLayoutError::Table { .. })));
    let mut l = toy();
    l.total_width = 3;
    assert!(matches!(l.check(), Err(TagLayoutError::Table { .. })));
}
