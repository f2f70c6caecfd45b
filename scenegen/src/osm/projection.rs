//! A local metric frame around an origin on the WGS84 ellipsoid: x east, y north, metres.
//!
//! The method is exact up to one dropped coordinate: a point at latitude φ, longitude λ
//! and height 0 on the ellipsoid goes to Earth-centred Earth-fixed (ECEF) coordinates, then
//! to the east-north-up (ENU) frame of the origin's tangent plane, and its `up` component
//! is dropped. The plane coordinates are therefore the orthogonal projection of the
//! ellipsoid onto the origin's tangent plane.
//!
//! Error bound (R ≈ 6.38 Mm, the local radius of curvature; d the distance from the
//! origin): a point lies d²/2R below the tangent plane (7.8 cm at 1 km: that is the dropped
//! height, not a horizontal error). Horizontal distances along the radius from the origin
//! shrink by the factor cos(d/R) ≈ 1 − d²/2R², distances across it are kept to first order,
//! and the straight chord between two points is shorter than the surface path by
//! s³/24R² for a segment of length s. At d = 1 km the scale error is 1.2·10⁻⁸ (1.2 µm per
//! 100 m), at 10 km 1.2·10⁻⁶ (0.12 mm per 100 m); the 1 cm per 100 m (10⁻⁴) bound holds out
//! to about 90 km from the origin. `tests/osm.rs` checks distances against Vincenty's
//! geodesic over the whole Helsinki extract.
//!
//! [`Projection::to_geodetic`] inverts [`Projection::to_local`] exactly: it finds the
//! point of the ellipsoid above or below `(x, y)` along the origin's up axis.

/// Semi-major axis of the WGS84 ellipsoid, metres.
pub const WGS84_A: f64 = 6_378_137.0;
/// Flattening of the WGS84 ellipsoid.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// First eccentricity squared of WGS84, `f (2 − f)`.
const E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// A local tangent-plane frame on WGS84: x east, y north, metres, origin at a given
/// latitude and longitude (see the module documentation for the error bound).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    lat: f64,
    lon: f64,
    origin: [f64; 3],
    east: [f64; 3],
    north: [f64; 3],
    up: [f64; 3],
}

impl Projection {
    /// A short name of the method, as written into generated scenario files.
    pub const METHOD: &'static str =
        "WGS84 geodetic -> ECEF -> ENU tangent plane at the origin, up dropped (orthographic)";

    /// The frame whose origin is at `lat`, `lon` (degrees, WGS84).
    pub fn new(lat: f64, lon: f64) -> Projection {
        let (phi, lambda) = (lat.to_radians(), lon.to_radians());
        let (sp, cp) = phi.sin_cos();
        let (sl, cl) = lambda.sin_cos();
        Projection {
            lat,
            lon,
            origin: ecef(phi, lambda, 0.0),
            east: [-sl, cl, 0.0],
            north: [-sp * cl, -sp * sl, cp],
            up: [cp * cl, cp * sl, sp],
        }
    }

    /// The origin: (latitude, longitude), degrees.
    pub fn origin(&self) -> (f64, f64) {
        (self.lat, self.lon)
    }

    /// The local coordinates `[x east, y north]`, metres, of the point at `lat`, `lon`
    /// (degrees) on the ellipsoid.
    pub fn to_local(&self, lat: f64, lon: f64) -> [f64; 2] {
        let p = ecef(lat.to_radians(), lon.to_radians(), 0.0);
        let d = sub(p, self.origin);
        [dot(d, self.east), dot(d, self.north)]
    }

    /// The (latitude, longitude), degrees, of the point of the ellipsoid whose local
    /// coordinates are `x`, `y` metres: the inverse of [`Projection::to_local`].
    pub fn to_geodetic(&self, x: f64, y: f64) -> (f64, f64) {
        // Points of the tangent plane's normal through (x, y): origin + x e + y n + u up.
        // Start below the plane by the sphere's sagitta and correct by the height found
        // (the up axis is within a few arc-minutes of the local normal, so each step gains
        // about eight digits).
        let mut u = -(x * x + y * y) / (2.0 * WGS84_A);
        let mut result = (self.lat, self.lon);
        for _ in 0..8 {
            let p = [
                self.origin[0] + x * self.east[0] + y * self.north[0] + u * self.up[0],
                self.origin[1] + x * self.east[1] + y * self.north[1] + u * self.up[1],
                self.origin[2] + x * self.east[2] + y * self.north[2] + u * self.up[2],
            ];
            let (phi, lambda, h) = geodetic(p);
            result = (phi.to_degrees(), lambda.to_degrees());
            if h.abs() < 1e-10 {
                break;
            }
            u -= h;
        }
        result
    }
}

/// ECEF coordinates, metres, of geodetic latitude `phi`, longitude `lambda` (radians)
/// and height `h` (metres).
fn ecef(phi: f64, lambda: f64, h: f64) -> [f64; 3] {
    let (sp, cp) = phi.sin_cos();
    let (sl, cl) = lambda.sin_cos();
    let n = WGS84_A / (1.0 - E2 * sp * sp).sqrt();
    [
        (n + h) * cp * cl,
        (n + h) * cp * sl,
        (n * (1.0 - E2) + h) * sp,
    ]
}

/// Geodetic latitude, longitude (radians) and height (metres) of an ECEF point, by
/// fixed-point iteration on the latitude (converges to 1e-15 rad near the surface).
fn geodetic(p: [f64; 3]) -> (f64, f64, f64) {
    let lambda = p[1].atan2(p[0]);
    let r = p[0].hypot(p[1]);
    let mut phi = p[2].atan2(r * (1.0 - E2));
    for _ in 0..10 {
        let sp = phi.sin();
        let n = WGS84_A / (1.0 - E2 * sp * sp).sqrt();
        let next = (p[2] + E2 * n * sp).atan2(r);
        let done = (next - phi).abs() < 1e-15;
        phi = next;
        if done {
            break;
        }
    }
    let (sp, cp) = phi.sin_cos();
    let n = WGS84_A / (1.0 - E2 * sp * sp).sqrt();
    // Height without dividing by cos φ (fine at the poles too).
    let h = r * cp + p[2] * sp - WGS84_A * WGS84_A / n;
    (phi, lambda, h)
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn origin_maps_to_zero_and_axes_point_east_and_north() {
        let p = Projection::new(60.17, 24.94);
        let o = p.to_local(60.17, 24.94);
        assert!(o[0].abs() < 1e-9 && o[1].abs() < 1e-9, "{o:?}");
        let north = p.to_local(60.171, 24.94);
        assert!(north[1] > 100.0 && north[0].abs() < 1e-6, "{north:?}");
        let east = p.to_local(60.17, 24.942);
        assert!(east[0] > 100.0 && east[1].abs() < 0.01, "{east:?}");
    }

    #[test]
    fn geodetic_round_trip() {
        let p = Projection::new(60.17, 24.94);
        for (x, y) in [
            (0.0, 0.0),
            (1000.0, -700.0),
            (-2500.0, 3100.0),
            (12.5, 0.25),
        ] {
            let (lat, lon) = p.to_geodetic(x, y);
            let back = p.to_local(lat, lon);
            assert!(
                (back[0] - x).abs() < 1e-7 && (back[1] - y).abs() < 1e-7,
                "({x}, {y}) -> ({lat}, {lon}) -> {back:?}"
            );
        }
    }
}
