//! OpenStreetMap import: an ordinary [`Scenario`] from an OSM PBF extract.
//!
//! [`import`] reads the file (with the `osmpbf` crate), projects it into a local metric
//! frame around an origin ([`Projection`]: x east, y north, metres), and builds:
//!
//! - **buildings** from every `building=*` way and `type=multipolygon` relation (outer
//!   rings as [`Footprint::Polygon`](sim::scenario::Footprint::Polygon); see
//!   [`buildings`](self) for the repairs and what is skipped);
//! - **street furniture** from nodes: `natural=tree` → tree, `highway=street_lamp`,
//!   `barrier=bollard` and `highway=traffic_signals` → pole, `amenity=bench` → a
//!   1.8 × 0.6 m box of kind bin, `highway=bus_stop` and `public_transport=platform` →
//!   bus shelter; traffic signals and shelters mapped on the carriageway are moved to its
//!   right edge, anything else in a lane, on a path, inside a building or overlapping
//!   other furniture is skipped;
//! - the **street network** (drivable `highway=*`, cycleways, footways; `oneway`,
//!   `lanes`, right-hand traffic) and, scaled by [`Traffic`] and drawn from a
//!   `ChaCha8Rng` seeded with [`ImportOptions::seed`], **traffic**: IDM cars in their
//!   lanes, IDM bikes on cycleways, social-force pedestrians on footways (crossing roads
//!   where OSM maps crossings), each on a random route through several connected ways
//!   (a loop where one is found); **parked cars** along residential streets;
//! - the **ego**: a scripted drive of 1–3 km along connected roads at 30 km/h.
//!
//! No route passes through or within a body's half width of a building (routes are cut
//! there, with a warning), and furniture or parked cars in an agent's way are removed:
//! the result passes [`sim::scenario::validate`], which [`import`] checks before
//! returning. Everything iterates in OSM id order and draws from one seeded generator:
//! the same file, options and seed give the same scenario, and [`Import::to_ron`] the same
//! text, byte for byte.
//!
//! Map data © OpenStreetMap contributors, available under the Open Database License
//! (ODbL) 1.0: [`ATTRIBUTION`] must go with any scenario made from it; [`Import::to_ron`]
//! writes it into the file's header.

mod buildings;
mod network;
mod place;
mod projection;
mod read;
mod spatial;

use std::path::{Path, PathBuf};

pub use network::{
    BIKE_OFFSET, CYCLABLE as CYCLABLE_HIGHWAYS, DRIVABLE as DRIVABLE_HIGHWAYS, LANE_WIDTH,
    WALKABLE as WALKABLE_HIGHWAYS,
};
pub use place::EGO_SPEED;
pub use projection::{Projection, WGS84_A, WGS84_F};

use crate::Traffic;
use crate::ron_file::{self, Layout};
use read::OsmData;
use sim::geometry::Vec2;
use sim::scenario::{Scenario, ValidationErrors};

/// The attribution that must accompany data derived from OpenStreetMap.
pub const ATTRIBUTION: &str =
    "© OpenStreetMap contributors, ODbL 1.0 (https://www.openstreetmap.org/copyright)";

/// What to import and how.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportOptions {
    /// Only what lies inside `[min_lon, min_lat, max_lon, max_lat]` (degrees); `None`: the
    /// whole file.
    pub bbox: Option<[f64; 4]>,
    /// Origin of the local frame, `(lat, lon)` degrees; `None`: the centre of the bbox,
    /// else of the file header's bounds, else of the nodes' bounds.
    pub origin: Option<(f64, f64)>,
    /// How much moving traffic.
    pub traffic: Traffic,
    /// Seed of every random draw (routes, speeds, parking); also the scenario's seed.
    pub seed: u64,
    /// Whether to park cars along residential streets.
    pub parked_cars: bool,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            bbox: None,
            origin: None,
            traffic: Traffic::Medium,
            seed: 0,
            parked_cars: true,
        }
    }
}

/// Why an import failed. Each names the file.
#[derive(Debug, thiserror::Error)]
pub enum OsmError {
    /// The file could not be read or is not a valid OSM PBF file.
    #[error("{}: cannot read it as an OSM PBF file: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What the PBF reader said.
        source: osmpbf::Error,
    },
    /// The PBF reader (`osmpbf`) panicked on malformed data (it unwraps, for one, a
    /// relation member of an unknown type): contained and reported.
    #[error("{}: malformed OSM data in blob {blob}: {message}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// The index of the blob, from 0.
        blob: usize,
        /// What the reader's panic said.
        message: String,
    },
    /// The options are not usable.
    #[error("{}: {message}", path.display())]
    Options {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The file (or the bbox) has nothing to build a scenario from.
    #[error("{}: {message}", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
        /// What is missing.
        message: String,
    },
    /// The roads and buildings span more than [`MAX_EXTENT`] on a side: not a city, and
    /// its street furniture and parked cars would not fit a scenario file.
    #[error(
        "{}: the roads and buildings span {:.0} km × {:.0} km, more than the {:.0} km a side the importer takes (cut the extract with --bbox)",
        path.display(), width / 1000.0, height / 1000.0, MAX_EXTENT / 1000.0
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// East–west extent, metres.
        width: f64,
        /// North–south extent, metres.
        height: f64,
    },
    /// The scenario built does not validate (a bug of the importer: please report it).
    #[error("{}: the imported scenario does not validate (an importer bug):\n{errors}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The validator's report.
        errors: ValidationErrors,
    },
}

/// The largest extent the importer takes, metres a side: 50 km (a city; the Helsinki
/// extract spans a few). A street to a node thousands of kilometres away (a 447-byte
/// file) made 1.9 million parked cars and a 214 MB scenario in 31 s.
pub const MAX_EXTENT: f64 = 50_000.0;

/// Counts of what the import made and left out.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImportStats {
    /// OSM elements tagged `building=*`: ways, plus multipolygon (and other) relations.
    pub building_elements: usize,
    /// Of those, imported (a relation with several outer rings counts once).
    pub buildings_imported: usize,
    /// Of those, skipped, each with a warning (named, or counted when outside the bbox or
    /// cut by the extract's edge).
    pub buildings_skipped: usize,
    /// Polygons in the scenario (one per outer ring).
    pub footprints: usize,
    /// Buildings repaired (an open ring closed).
    pub buildings_repaired: usize,
    /// Pieces of street furniture placed.
    pub furniture: usize,
    /// Candidate furniture nodes skipped (outside the bbox, inside a building, on a lane
    /// or path, overlapping other furniture, or in an agent's way).
    pub furniture_skipped: usize,
    /// Parked cars placed.
    pub parked: usize,
    /// Moving cars placed.
    pub cars: usize,
    /// Bikes placed.
    pub bikes: usize,
    /// Pedestrians placed.
    pub pedestrians: usize,
    /// Pedestrian routes that cross a road at a `highway=crossing` node.
    pub pedestrians_crossing: usize,
    /// Agent routes cut short, or dropped, because they came too close to a building.
    pub routes_cut: usize,
    /// Length of the drivable network (both directions counted), metres.
    pub road_length: f64,
    /// Length of the ego's route, metres.
    pub ego_route_length: f64,
}

/// The result of an import.
#[derive(Clone, Debug, PartialEq)]
pub struct Import {
    /// The scenario (valid).
    pub scenario: Scenario,
    /// What was repaired or left out, one line each (counted where many).
    pub warnings: Vec<String>,
    /// The local frame: maps scenario coordinates back to latitude and longitude.
    pub projection: Projection,
    /// What was made and left out.
    pub stats: ImportStats,
    /// The source file's name (without its directories) and size in bytes, as recorded
    /// in the header of [`Import::to_ron`].
    pub source: (String, u64),
}

/// What the passes share: the data, the frame, the bounding box.
pub(crate) struct Context<'a> {
    pub data: &'a OsmData,
    pub projection: Projection,
    pub bbox: Option<[f64; 4]>,
}

impl Context<'_> {
    /// Local coordinates of a node, rounded to the millimetre; `None` when the file does
    /// not have it.
    pub fn local(&self, node: i64) -> Option<Vec2> {
        let [lat, lon] = *self.data.nodes.get(&node)?;
        let p = self.projection.to_local(lat, lon);
        Some([
            (p[0] * 1000.0).round() / 1000.0,
            (p[1] * 1000.0).round() / 1000.0,
        ])
    }

    /// Whether a node lies in the bounding box (true without one; false for a node the
    /// file does not have).
    pub fn node_in_bbox(&self, node: i64) -> bool {
        let Some(&[lat, lon]) = self.data.nodes.get(&node) else {
            return false;
        };
        match self.bbox {
            None => true,
            Some([min_lon, min_lat, max_lon, max_lat]) => {
                lon >= min_lon && lon <= max_lon && lat >= min_lat && lat <= max_lat
            }
        }
    }
}

fn check_options(path: &Path, options: &ImportOptions) -> Result<(), OsmError> {
    let bad = |message: String| OsmError::Options {
        path: path.to_path_buf(),
        message,
    };
    if let Some([min_lon, min_lat, max_lon, max_lat]) = options.bbox {
        let finite = [min_lon, min_lat, max_lon, max_lat]
            .iter()
            .all(|v| v.is_finite());
        if !(finite && min_lon < max_lon && min_lat < max_lat)
            || min_lat < -90.0
            || max_lat > 90.0
            || min_lon < -180.0
            || max_lon > 180.0
        {
            return Err(bad(format!(
                "bbox {min_lon},{min_lat},{max_lon},{max_lat} is not MIN_LON,MIN_LAT,MAX_LON,MAX_LAT \
                 with min < max, latitudes in [-90, 90] and longitudes in [-180, 180]"
            )));
        }
    }
    if let Some((lat, lon)) = options.origin
        && !(lat.is_finite() && lon.is_finite() && lat.abs() <= 90.0 && lon.abs() <= 180.0)
    {
        return Err(bad(format!(
            "origin {lat},{lon} is not LAT,LON with a latitude in [-90, 90] and a longitude in [-180, 180]"
        )));
    }
    Ok(())
}

/// Imports an OSM PBF file as a scenario (see the module documentation).
pub fn import(path: &Path, options: &ImportOptions) -> Result<Import, OsmError> {
    check_options(path, options)?;
    let data = read::read(path)?;
    let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string());
    let centre = |b: [f64; 4]| (0.5 * (b[1] + b[3]), 0.5 * (b[0] + b[2]));
    let origin = options
        .origin
        .or(options.bbox.map(centre))
        .or(data.header_bbox.map(centre))
        .or(data.node_bounds().map(centre))
        .ok_or_else(|| OsmError::Empty {
            path: path.to_path_buf(),
            message: "the file has no nodes".to_string(),
        })?;
    let ctx = Context {
        data: &data,
        projection: Projection::new(origin.0, origin.1),
        bbox: options.bbox,
    };
    let name = file_name
        .strip_suffix(".osm.pbf")
        .or_else(|| file_name.strip_suffix(".pbf"))
        .unwrap_or(&file_name)
        .to_string();
    let built = place::build(&ctx, options, path, &name, &file_name)?;
    let import = Import {
        scenario: built.scenario,
        warnings: built.warnings,
        projection: ctx.projection,
        stats: built.stats,
        source: (file_name, size),
    };
    sim::scenario::validate(&import.scenario, &path.display().to_string()).map_err(|errors| {
        OsmError::Invalid {
            path: path.to_path_buf(),
            errors,
        }
    })?;
    Ok(import)
}

impl Import {
    /// The header of the import's scenario file: the source file, the attribution, the
    /// projection (method and origin) and the import's figures, one line each (without the
    /// `// ` that [`Import::to_ron`] puts before each).
    ///
    /// It names the module `sim::osm` (this module's path before it moved to
    /// `urbanscan-scenegen`): the text of scenario files stays as it was.
    pub fn header(&self) -> Vec<String> {
        let (lat, lon) = self.projection.origin();
        let s = &self.stats;
        vec![
            format!(
                "Imported from the OpenStreetMap extract {} ({} bytes) by sim::osm (urbanscan import-osm).",
                self.source.0, self.source.1
            ),
            format!("Map data {ATTRIBUTION}."),
            format!(
                "Frame: x east, y north, metres; projection: {}; origin lat {lat:.9}, lon {lon:.9} (degrees, WGS84).",
                Projection::METHOD
            ),
            format!(
                "Back to latitude/longitude: sim::osm::Projection::new({lat:.9}, {lon:.9}).to_geodetic(x, y)."
            ),
            format!(
                "Buildings: {} of {} OSM elements imported ({} polygons), {} skipped; furniture {}; parked cars {}; \
                 cars {}, bikes {}, pedestrians {}; ego route {:.0} m.",
                s.buildings_imported,
                s.building_elements,
                s.footprints,
                s.buildings_skipped,
                s.furniture,
                s.parked,
                s.cars,
                s.bikes,
                s.pedestrians,
                s.ego_route_length
            ),
            format!(
                "Import warnings: {} (see `urbanscan import-osm` output).",
                self.warnings.len()
            ),
        ]
    }

    /// The scenario file: the [`header`](Import::header) as comments, then the scenario
    /// as RON in the compact layout ([`crate::ron_file::write`]). The same import always
    /// gives the same text.
    pub fn to_ron(&self) -> String {
        ron_file::write(&self.scenario, &self.header(), Layout::Compact)
    }
}
