//! The family tables read from the AprilTag C library against the official tag images
//! (apriltag-imgs, one pixel per cell), and the family the library lacks.

use crate::common;
use kinesight_vision::apriltag::family_layout;
use kinesight_vision::{Error, TagFamily};

#[test]
fn official_tag_images_match_the_family_tables() {
    let root = require_testdata!("apriltag-imgs");
    // Every id of tag36h11 and tag16h5.
    for (family, dir, prefix, n) in [
        (TagFamily::Tag36h11, "tag36h11", "tag36_11_", 587),
        (TagFamily::Tag16h5, "tag16h5", "tag16_05_", 30),
    ] {
        let layout = family_layout(family).unwrap();
        assert_eq!(layout.ncodes(), n);
        assert_eq!(layout.family, family);
        for id in 0..n as u32 {
            let png = kinesight_vision::load_gray(root.join(format!("{dir}/{prefix}{id:05}.png")))
                .unwrap();
            let cells = layout.cells(id).unwrap();
            assert_eq!(png.width(), layout.total_width);
            let bits: Vec<u8> =
                png.as_slice().iter().map(|&p| if p > 127 { 255 } else { 0 }).collect();
            assert_eq!(bits, cells, "{family} id {id}");
        }
    }
}

#[test]
fn every_family_of_the_c_library_has_a_usable_table() {
    for family in TagFamily::ALL {
        match family_layout(family) {
            Ok(layout) => {
                layout.check().unwrap();
                assert_eq!(layout.ncodes(), family.codes(), "{family}");
                assert_eq!(layout.nbits, family.bits(), "{family}");
                // the same table twice: read once, cached
                assert!(std::ptr::eq(layout, family_layout(family).unwrap()));
            }
            Err(e) => {
                assert_eq!(family, TagFamily::Tag36h10);
                assert!(matches!(e, Error::UnsupportedFamily { family: "tag36h10", .. }), "{e}");
            }
        }
    }
}
