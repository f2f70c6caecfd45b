"""Independent figures of an OSM PBF file for scenegen/tests/osm.rs, read with pyosmium.

Usage: count_osm.py FILE [WAY_ID ...]

Prints one JSON object:
- building_ways: ways tagged building=*;
- building_relations: relations tagged building=* (type=multipolygon or not);
- building_multipolygons: those of type=multipolygon;
- areas: for each WAY_ID (a closed way), its area on the WGS84 ellipsoid in square metres.

The area is the spherical excess of the ring (the sum of the excesses of the triangles
fanned from its first vertex, Eriksson's tan(E/2) formula) on the sphere of the ellipsoid's
Gaussian mean radius sqrt(M N) at the ring's mean latitude: at that latitude the sphere's
area element R^2 cos(phi) dphi dlambda equals the ellipsoid's M N cos(phi) dphi dlambda, so
over a building a few hundred metres across the relative error is below 1e-5.
"""

import json
import math
import sys

import osmium

A = 6378137.0
F = 1 / 298.257223563
E2 = F * (2 - F)


def unit(lat, lon):
    phi, lam = math.radians(lat), math.radians(lon)
    return (math.cos(phi) * math.cos(lam), math.cos(phi) * math.sin(lam), math.sin(phi))


def triangle_excess(a, b, c):
    """Spherical excess of the triangle of unit vectors a, b, c (signed by winding)."""
    cross = (b[1] * c[2] - b[2] * c[1], b[2] * c[0] - b[0] * c[2], b[0] * c[1] - b[1] * c[0])
    triple = a[0] * cross[0] + a[1] * cross[1] + a[2] * cross[2]
    dot = lambda u, v: u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    return 2 * math.atan2(triple, 1 + dot(a, b) + dot(b, c) + dot(c, a))


def ring_area(points):
    """Area, m^2, of a ring of (lat, lon) degrees (not closed: first point not repeated)."""
    mean_lat = math.radians(sum(p[0] for p in points) / len(points))
    s2 = math.sin(mean_lat) ** 2
    m = A * (1 - E2) / (1 - E2 * s2) ** 1.5
    n = A / math.sqrt(1 - E2 * s2)
    radius2 = m * n
    vectors = [unit(lat, lon) for lat, lon in points]
    excess = sum(
        triangle_excess(vectors[0], vectors[i], vectors[i + 1]) for i in range(1, len(vectors) - 1)
    )
    return abs(excess) * radius2


def main():
    path = sys.argv[1]
    wanted = {int(x) for x in sys.argv[2:]}
    ways = relations = multipolygons = 0
    areas = {}
    for obj in osmium.FileProcessor(path).with_locations():
        if obj.is_way():
            if "building" in obj.tags:
                ways += 1
            if obj.id in wanted:
                points = [(n.location.lat, n.location.lon) for n in obj.nodes]
                if points and points[0] == points[-1]:
                    points.pop()
                areas[f"way/{obj.id}"] = ring_area(points)
        elif obj.is_relation() and "building" in obj.tags:
            relations += 1
            if obj.tags.get("type") == "multipolygon":
                multipolygons += 1
    print(
        json.dumps(
            {
                "building_ways": ways,
                "building_relations": relations,
                "building_multipolygons": multipolygons,
                "areas": areas,
            },
            sort_keys=True,
        )
    )


if __name__ == "__main__":
    main()
