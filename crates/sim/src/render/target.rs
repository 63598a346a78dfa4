//! Planar targets: what is printed on a sheet lying in the plane `z = 0` of the target frame.
//!
//! A [`Target`] is a list of [`Primitive`]s painted in order (a later one over an earlier one),
//! plus what the ground truth reports for it: feature points (tag corners, chessboard corners,
//! dot centres, polygon vertices), line segments and regions with analytic moments.
//!
//! Target coordinates: metres, `x` to the right and `y` up as the target is printed, `z` out of
//! the printed face (towards a camera that sees it). This is the tag frame of
//! [`tag_object_points`]; a chessboard's and a dot grid's origin is their
//! centre too. Gray levels are 8-bit reflectances (0 black, 255 white), scaled by the
//! renderer's exposure.

use kinesight_stage::tag::{TagFamily, tag_object_points};
use nalgebra::Point3;

use super::RenderError;
use super::geometry::{P2, twice_signed_area};
use kinesight_stage::tag::FamilyLayout;

/// A grid of `nx x ny` rectangular cells of uniform gray levels (tags, chessboards, sheets).
#[derive(Debug, Clone, PartialEq)]
pub struct CellGrid {
    /// Target coordinates of the grid's top-left corner (as printed: smallest x, largest y).
    pub(crate) origin: P2,
    /// Cell width (along x) and height (along y), metres.
    pub(crate) cell: P2,
    pub(crate) nx: usize,
    pub(crate) ny: usize,
    /// Row-major from the top row (largest y) as printed.
    pub(crate) values: Vec<u8>,
}

impl CellGrid {
    /// A grid with its top-left corner at `origin` (target coordinates), cells `cell_width x
    /// cell_height` metres, `values` row-major from the top row (`nx * ny` of them).
    pub fn new(
        origin: [f64; 2],
        cell_width: f64,
        cell_height: f64,
        nx: usize,
        ny: usize,
        values: Vec<u8>,
    ) -> Result<Self, RenderError> {
        finite2("grid origin", origin)?;
        positive("grid cell width", cell_width)?;
        positive("grid cell height", cell_height)?;
        if nx == 0 || ny == 0 || values.len() != nx * ny {
            return Err(RenderError::invalid_target(
                "grid values",
                format!("{} values for a {nx} x {ny} grid", values.len()),
            ));
        }
        Ok(Self { origin, cell: [cell_width, cell_height], nx, ny, values })
    }

    /// A uniform rectangle `[x0, x1] x [y0, y1]` (a sheet of paper).
    pub fn rectangle(x0: f64, x1: f64, y0: f64, y1: f64, value: u8) -> Result<Self, RenderError> {
        if !(x1 > x0 && y1 > y0) {
            return Err(RenderError::invalid_target(
                "rectangle",
                format!("[{x0}, {x1}] x [{y0}, {y1}] is empty"),
            ));
        }
        Self::new([x0, y1], x1 - x0, y1 - y0, 1, 1, vec![value])
    }

    /// Bounds `[x_min, x_max, y_min, y_max]` in target coordinates.
    pub fn bounds(&self) -> [f64; 4] {
        let [x0, y1] = self.origin;
        [x0, x0 + self.cell[0] * self.nx as f64, y1 - self.cell[1] * self.ny as f64, y1]
    }

    /// The gray level of cell `(column, row)`.
    pub fn value(&self, column: usize, row: usize) -> Option<u8> {
        (column < self.nx && row < self.ny).then(|| self.values[row * self.nx + column])
    }
}

/// A filled simple polygon (convex or not) of one gray level.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    pub(crate) vertices: Vec<P2>,
    pub(crate) value: u8,
    pub(crate) bounds: [f64; 4],
}

impl Polygon {
    /// A polygon from its vertices in order (either orientation, at least 3, not
    /// self-intersecting), target coordinates.
    pub fn new(vertices: Vec<[f64; 2]>, value: u8) -> Result<Self, RenderError> {
        if vertices.len() < 3 {
            return Err(RenderError::invalid_target(
                "polygon vertices",
                format!("{} vertices, at least 3 needed", vertices.len()),
            ));
        }
        for (i, v) in vertices.iter().enumerate() {
            if !(v[0].is_finite() && v[1].is_finite()) {
                return Err(RenderError::invalid_target(
                    "polygon vertices",
                    format!("vertex {i} is not finite ({v:?})"),
                ));
            }
        }
        if twice_signed_area(&vertices) == 0.0 {
            return Err(RenderError::invalid_target("polygon vertices", "zero area".into()));
        }
        let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
        for v in &vertices {
            b = [b[0].min(v[0]), b[1].max(v[0]), b[2].min(v[1]), b[3].max(v[1])];
        }
        Ok(Self { vertices, value, bounds: b })
    }

    /// The vertices.
    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.vertices
    }
}

/// A filled disc (a dot).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    pub(crate) centre: P2,
    pub(crate) radius: f64,
    pub(crate) value: u8,
}

impl Disc {
    /// A disc of `radius` metres centred at `centre` (target coordinates).
    pub fn new(centre: [f64; 2], radius: f64, value: u8) -> Result<Self, RenderError> {
        finite2("disc centre", centre)?;
        positive("disc radius", radius)?;
        Ok(Self { centre, radius, value })
    }

    /// Bounds `[x_min, x_max, y_min, y_max]`.
    pub fn bounds(&self) -> [f64; 4] {
        let [x, y] = self.centre;
        let r = self.radius;
        [x - r, x + r, y - r, y + r]
    }
}

/// One painted shape of a target.
#[derive(Debug, Clone, PartialEq)]
pub enum Primitive {
    /// A grid of cells (tags, chessboards, sheets).
    Grid(CellGrid),
    /// A polygon (line stripes, polygons).
    Polygon(Polygon),
    /// A disc (dots).
    Disc(Disc),
}

impl Primitive {
    /// Bounds `[x_min, x_max, y_min, y_max]` in target coordinates.
    pub fn bounds(&self) -> [f64; 4] {
        match self {
            Primitive::Grid(g) => g.bounds(),
            Primitive::Polygon(p) => p.bounds,
            Primitive::Disc(d) => d.bounds(),
        }
    }
}

/// What a target is, for its ground truth.
#[derive(Debug, Clone, PartialEq)]
pub enum TargetKind {
    /// An AprilTag; feature points: its 4 corners in the detector's order.
    Tag {
        /// The family.
        family: TagFamily,
        /// The id.
        id: u32,
        /// Side of the `width_at_border` square (what the detector's corners span), metres.
        size: f64,
    },
    /// A chessboard; feature points: its inner corners, row-major.
    Chessboard {
        /// Squares along x.
        columns: usize,
        /// Squares along y.
        rows: usize,
        /// Side of a square, metres.
        square: f64,
    },
    /// Dots; feature points: their centres; regions: the dots.
    Dots {
        /// The dots' radius, metres.
        radius: f64,
    },
    /// Straight stripes; lines: their centre lines.
    Lines,
    /// One polygon; feature points: its vertices; regions: the polygon.
    Polygon,
    /// Primitives given by the user; no features.
    Custom,
}

/// A region of a target whose image moments the ground truth reports.
#[derive(Debug, Clone, PartialEq)]
pub enum Region {
    /// A disc `(centre, radius)`.
    Disc([f64; 2], f64),
    /// A polygon.
    Polygon(Vec<[f64; 2]>),
}

/// A straight stripe: a rectangle of `width` metres around the segment `from -> to`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stripe {
    /// One end of the centre line (target coordinates).
    pub from: [f64; 2],
    /// The other end.
    pub to: [f64; 2],
    /// Width, metres.
    pub width: f64,
    /// Gray level.
    pub value: u8,
}

/// The colours and quiet zone of a tag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagStyle {
    /// White cells added around the family's `total_width` grid (default 1).
    pub margin_cells: usize,
    /// Gray level of black cells (default 0).
    pub black: u8,
    /// Gray level of white cells (default 255).
    pub white: u8,
}

impl Default for TagStyle {
    fn default() -> Self {
        Self { margin_cells: 1, black: 0, white: 255 }
    }
}

/// A planar target: primitives and ground-truth features (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    pub(crate) kind: TargetKind,
    pub(crate) primitives: Vec<Primitive>,
    pub(crate) points: Vec<Point3<f64>>,
    pub(crate) lines: Vec<[Point3<f64>; 2]>,
    pub(crate) regions: Vec<Region>,
}

impl Target {
    /// AprilTag `id` of the family `layout` describes, the `width_at_border` square `size`
    /// metres wide (the detector's corners; `tag_object_points(size)`), one white cell of margin.
    pub fn tag(layout: &FamilyLayout, id: u32, size: f64) -> Result<Self, RenderError> {
        Self::tag_with(layout, id, size, &TagStyle::default())
    }

    /// [`Target::tag`] with explicit colours and margin. The cells are those of the C
    /// library's `apriltag_to_image` (see [`FamilyLayout::cells`]).
    pub fn tag_with(
        layout: &FamilyLayout,
        id: u32,
        size: f64,
        style: &TagStyle,
    ) -> Result<Self, RenderError> {
        positive("tag size", size)?;
        layout.check()?;
        let cells = layout.cells(id)?;
        let tw = layout.total_width;
        let m = style.margin_cells;
        let n = tw + 2 * m;
        let mut values = vec![style.white; n * n];
        for r in 0..tw {
            for c in 0..tw {
                values[(r + m) * n + c + m] =
                    if cells[r * tw + c] != 0 { style.white } else { style.black };
            }
        }
        let cell = size / layout.width_at_border as f64;
        // The width_at_border square spans [-size/2, size/2]; it starts border_start + m cells in.
        let off = (layout.border_start() + m) as f64 * cell;
        let origin = [-0.5 * size - off, 0.5 * size + off];
        let grid = CellGrid::new(origin, cell, cell, n, n, values)?;
        let points = tag_object_points(size).to_vec();
        Ok(Self {
            kind: TargetKind::Tag { family: layout.family, id, size },
            primitives: vec![Primitive::Grid(grid)],
            points,
            lines: Vec::new(),
            regions: Vec::new(),
        })
    }

    /// A chessboard of `columns x rows` squares of side `square` metres, centred on the origin,
    /// the top-left square black, with a white margin of `margin` metres. Feature points: the
    /// `(columns - 1) x (rows - 1)` inner corners, row-major from the top-left one (x growing
    /// first, then y decreasing), as a calibration's object points.
    pub fn chessboard(
        columns: usize,
        rows: usize,
        square: f64,
        margin: f64,
    ) -> Result<Self, RenderError> {
        if columns < 2 || rows < 2 {
            return Err(RenderError::invalid_target(
                "chessboard size",
                format!("{columns} x {rows} squares: at least 2 x 2 needed"),
            ));
        }
        positive("chessboard square", square)?;
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(RenderError::invalid_target(
                "chessboard margin",
                format!("{margin} is not finite and >= 0"),
            ));
        }
        let (w, h) = (columns as f64 * square, rows as f64 * square);
        let mut values = vec![255u8; columns * rows];
        for r in 0..rows {
            for c in 0..columns {
                if (r + c) % 2 == 0 {
                    values[r * columns + c] = 0;
                }
            }
        }
        let mut primitives = Vec::new();
        if margin > 0.0 {
            primitives.push(Primitive::Grid(CellGrid::rectangle(
                -0.5 * w - margin,
                0.5 * w + margin,
                -0.5 * h - margin,
                0.5 * h + margin,
                255,
            )?));
        }
        let grid = CellGrid::new([-0.5 * w, 0.5 * h], square, square, columns, rows, values)?;
        primitives.push(Primitive::Grid(grid));
        let mut points = Vec::with_capacity((columns - 1) * (rows - 1));
        for r in 1..rows {
            for c in 1..columns {
                points.push(Point3::new(
                    -0.5 * w + c as f64 * square,
                    0.5 * h - r as f64 * square,
                    0.0,
                ));
            }
        }
        Ok(Self {
            kind: TargetKind::Chessboard { columns, rows, square },
            primitives,
            points,
            lines: Vec::new(),
            regions: Vec::new(),
        })
    }

    /// A `columns x rows` grid of black dots of `radius` metres, `spacing` metres apart,
    /// centred on the origin, on a white sheet extending `spacing` beyond the outer dots.
    /// Feature points: the centres, row-major from the top-left one.
    pub fn dot_grid(
        columns: usize,
        rows: usize,
        spacing: f64,
        radius: f64,
    ) -> Result<Self, RenderError> {
        positive("dot spacing", spacing)?;
        if columns == 0 || rows == 0 {
            return Err(RenderError::invalid_target(
                "dot grid size",
                format!("{columns} x {rows} dots"),
            ));
        }
        if !(radius > 0.0 && 2.0 * radius < spacing) {
            return Err(RenderError::invalid_target(
                "dot radius",
                format!("{radius} must be positive and below half the spacing {spacing}"),
            ));
        }
        let (w, h) = ((columns - 1) as f64 * spacing, (rows - 1) as f64 * spacing);
        let mut centres = Vec::with_capacity(columns * rows);
        for r in 0..rows {
            for c in 0..columns {
                centres.push([-0.5 * w + c as f64 * spacing, 0.5 * h - r as f64 * spacing]);
            }
        }
        let sheet = [-0.5 * w - spacing, 0.5 * w + spacing, -0.5 * h - spacing, 0.5 * h + spacing];
        Self::dots(&centres, radius, 0, Some((sheet, 255)))
    }

    /// Dots of `radius` metres and gray level `value` at `centres`, over an optional sheet
    /// `([x_min, x_max, y_min, y_max], gray level)`.
    pub fn dots(
        centres: &[[f64; 2]],
        radius: f64,
        value: u8,
        sheet: Option<([f64; 4], u8)>,
    ) -> Result<Self, RenderError> {
        let mut primitives = sheet_primitive(sheet)?;
        let mut points = Vec::with_capacity(centres.len());
        let mut regions = Vec::with_capacity(centres.len());
        for &c in centres {
            primitives.push(Primitive::Disc(Disc::new(c, radius, value)?));
            points.push(Point3::new(c[0], c[1], 0.0));
            regions.push(Region::Disc(c, radius));
        }
        Ok(Self {
            kind: TargetKind::Dots { radius },
            primitives,
            points,
            lines: Vec::new(),
            regions,
        })
    }

    /// Straight stripes over an optional sheet; the ground truth reports each stripe's centre
    /// line.
    pub fn lines(stripes: &[Stripe], sheet: Option<([f64; 4], u8)>) -> Result<Self, RenderError> {
        let mut primitives = sheet_primitive(sheet)?;
        let mut lines = Vec::with_capacity(stripes.len());
        for s in stripes {
            finite2("stripe from", s.from)?;
            finite2("stripe to", s.to)?;
            positive("stripe width", s.width)?;
            let (dx, dy) = (s.to[0] - s.from[0], s.to[1] - s.from[1]);
            let len = dx.hypot(dy);
            if len == 0.0 {
                return Err(RenderError::invalid_target("stripe", "from == to".into()));
            }
            let (nx, ny) = (-dy / len * 0.5 * s.width, dx / len * 0.5 * s.width);
            let v = vec![
                [s.from[0] - nx, s.from[1] - ny],
                [s.to[0] - nx, s.to[1] - ny],
                [s.to[0] + nx, s.to[1] + ny],
                [s.from[0] + nx, s.from[1] + ny],
            ];
            primitives.push(Primitive::Polygon(Polygon::new(v, s.value)?));
            lines
                .push([Point3::new(s.from[0], s.from[1], 0.0), Point3::new(s.to[0], s.to[1], 0.0)]);
        }
        Ok(Self {
            kind: TargetKind::Lines,
            primitives,
            points: Vec::new(),
            lines,
            regions: Vec::new(),
        })
    }

    /// One filled polygon over an optional sheet; the ground truth reports its projected
    /// vertices and the moments of its image.
    pub fn polygon(
        vertices: &[[f64; 2]],
        value: u8,
        sheet: Option<([f64; 4], u8)>,
    ) -> Result<Self, RenderError> {
        let mut primitives = sheet_primitive(sheet)?;
        let polygon = Polygon::new(vertices.to_vec(), value)?;
        primitives.push(Primitive::Polygon(polygon));
        Ok(Self {
            kind: TargetKind::Polygon,
            primitives,
            points: vertices.iter().map(|v| Point3::new(v[0], v[1], 0.0)).collect(),
            lines: Vec::new(),
            regions: vec![Region::Polygon(vertices.to_vec())],
        })
    }

    /// A target of the user's primitives, painted in order; no ground-truth features.
    pub fn custom(primitives: Vec<Primitive>) -> Result<Self, RenderError> {
        if primitives.is_empty() {
            return Err(RenderError::invalid_target("primitives", "none given".into()));
        }
        Ok(Self {
            kind: TargetKind::Custom,
            primitives,
            points: Vec::new(),
            lines: Vec::new(),
            regions: Vec::new(),
        })
    }

    /// What the target is.
    pub fn kind(&self) -> &TargetKind {
        &self.kind
    }

    /// The primitives, in painting order.
    pub fn primitives(&self) -> &[Primitive] {
        &self.primitives
    }

    /// The feature points in the target frame (their meaning depends on [`Target::kind`]):
    /// the object points a pose or calibration solver pairs with the ground truth's pixels.
    pub fn object_points(&self) -> &[Point3<f64>] {
        &self.points
    }

    /// The line segments whose image lines the ground truth reports.
    pub fn line_segments(&self) -> &[[Point3<f64>; 2]] {
        &self.lines
    }

    /// The regions whose image moments the ground truth reports.
    pub fn regions(&self) -> &[Region] {
        &self.regions
    }

    /// Bounds `[x_min, x_max, y_min, y_max]` of everything painted.
    pub fn bounds(&self) -> [f64; 4] {
        let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
        for p in &self.primitives {
            let q = p.bounds();
            b = [b[0].min(q[0]), b[1].max(q[1]), b[2].min(q[2]), b[3].max(q[3])];
        }
        b
    }
}

fn sheet_primitive(sheet: Option<([f64; 4], u8)>) -> Result<Vec<Primitive>, RenderError> {
    Ok(match sheet {
        Some(([x0, x1, y0, y1], v)) => {
            vec![Primitive::Grid(CellGrid::rectangle(x0, x1, y0, y1, v)?)]
        }
        None => Vec::new(),
    })
}

fn positive(field: &'static str, v: f64) -> Result<(), RenderError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(RenderError::invalid_target(field, format!("{v} is not finite and positive")))
    }
}

fn finite2(field: &'static str, v: [f64; 2]) -> Result<(), RenderError> {
    if v[0].is_finite() && v[1].is_finite() {
        Ok(())
    } else {
        Err(RenderError::invalid_target(field, format!("{v:?} is not finite")))
    }
}
