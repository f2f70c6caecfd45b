"""The Python package (python/, `import urbanscan`) against independent references: the
`urbanscan` binary's own outputs (Parquet read with pyarrow, detections.jsonl,
report.json, `check` messages, `generate` / `import-osm` text).

Run by tests/python_package.rs (which passes the binary as URBANSCAN_BIN) after
scripts/test.sh has built the package into target/pyenv with `maturin develop`.
"""

import gzip
import json
import math
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import urbanscan

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests/data/small-street.ron"
DEFAULT = ROOT / "scenarios/default-street.ron"
INTEL = ROOT / "detector/tests/data/intel.jsonl.gz"


@pytest.fixture(scope="session")
def binary():
    path = os.environ.get("URBANSCAN_BIN")
    assert path, "URBANSCAN_BIN must name the urbanscan binary (tests/python_package.rs sets it)"
    return path


def cli(binary, *args, ok=True):
    out = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
    if ok:
        assert out.returncode == 0, out.stderr
    return out


def bits(a):
    """The array's bytes: equality bit for bit (NaN and -0.0 included)."""
    a = np.ascontiguousarray(a)
    return a.view(np.uint8)


def parquet_lists(table, name, dtype):
    return np.array(table.column(name).to_pylist(), dtype=dtype)


# --- simulation ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "path,args,set_,seed,duration",
    [
        (SMALL, ["--seed", "11"], None, 11, None),
        (DEFAULT, ["--duration", "2", "--set", "ego.speed=12.5"], {"ego.speed": 12.5}, None, 2.0),
    ],
)
def test_ranges_and_labels_are_bit_identical_to_the_cli_parquet(
    binary, tmp_path, path, args, set_, seed, duration
):
    out = tmp_path / "sim"
    cli(binary, "simulate", path, "--out", out, *args)
    scans = pq.read_table(out / "scans.parquet")
    objects = pq.read_table(out / "objects.parquet")

    sc = urbanscan.Scenario.load(path, set=set_)
    if set_:
        assert sc.params["ego.speed"] == 12.5
    sim = urbanscan.Simulator(sc, seed=seed, duration=duration)
    assert len(sim) == scans.num_rows
    b = sim.batch(100_000)
    assert sim.batch(1) is None
    n, beams = b["ranges"].shape
    assert n == scans.num_rows and beams == sim.beam_count

    assert (b["frame"] == np.array(scans.column("frame").to_pylist(), np.uint64)).all()
    assert bits(b["stamp"]).tobytes() == bits(np.array(scans.column("stamp").to_pylist())).tobytes()
    for ours, theirs, dtype in [
        ("ranges", "ranges", np.float32),
        ("true_range", "true_ranges", np.float32),
        ("beam_time", "beam_time", np.float32),
        ("class_id", "class_id", np.uint8),
        ("instance", "instance_id", np.uint32),
        ("moving", "moving", np.bool_),
        ("mixed", "mixed", np.bool_),
    ]:
        expected = parquet_lists(scans, theirs, dtype)
        assert b[ours].dtype == dtype, ours
        assert bits(b[ours]).tobytes() == bits(expected).tobytes(), ours
    velocity = np.stack(
        [parquet_lists(scans, "hit_vx", np.float32), parquet_lists(scans, "hit_vy", np.float32)], axis=-1
    )
    assert bits(b["velocity"]).tobytes() == bits(velocity).tobytes()
    pose = np.stack(
        [
            np.array(scans.column(c).to_pylist())
            for c in ["sensor_x", "sensor_y", "sensor_yaw", "sensor_x_last", "sensor_y_last", "sensor_yaw_last"]
        ],
        axis=-1,
    ).reshape(n, 2, 3)
    assert bits(b["pose"]).tobytes() == bits(pose).tobytes()
    assert np.isinf(b["ranges"]).any(), "no-return beams are +inf"

    o = b["objects"]
    assert (o["frame"] == np.array(objects.column("frame").to_pylist(), np.uint64)).all()
    assert (o["instance"] == np.array(objects.column("instance_id").to_pylist(), np.uint32)).all()
    assert (o["class_id"] == np.array(objects.column("class_id").to_pylist(), np.uint8)).all()
    xy = np.stack([objects.column(c).to_numpy() for c in ["x", "y", "yaw"]], axis=-1)
    assert bits(o["pose_in_sensor"]).tobytes() == bits(xy).tobytes()
    assert (o["moving"] == objects.column("moving").to_numpy(zero_copy_only=False)).all()

    # Frame by frame gives the same arrays as the batch.
    frames = list(urbanscan.Simulator(sc, seed=seed, duration=duration))
    assert len(frames) == n
    for i in (0, n // 2, n - 1):
        f = frames[i]
        assert f.frame == i
        assert bits(f.ranges).tobytes() == bits(b["ranges"][i]).tobytes()
        assert bits(f.velocity).tobytes() == bits(b["velocity"][i]).tobytes()
        assert (f.class_id == b["class_id"][i]).all()
        assert bits(f.pose).tobytes() == bits(b["pose"][i]).tobytes()
        assert f.angle_min == scans.column("angle_min")[i].as_py()
        assert f.angles.shape == (beams,) and not f.angles.flags.writeable


def test_take_and_iteration_cover_the_duration_once():
    sim = urbanscan.Simulator(urbanscan.Scenario.load(SMALL))
    first = sim.take(10)
    assert [f.frame for f in first] == list(range(10))
    rest = list(sim)
    assert len(first) + len(rest) == len(sim) == sim.position
    assert sim.take(5) == [] and sim.batch(5) is None


def test_iterating_a_60_s_scenario_twice_gives_equal_arrays():
    sc = urbanscan.Scenario.default()
    assert sc.duration == 60.0

    def drive():
        ranges, labels, poses = [], [], []
        for f in urbanscan.Simulator(sc):
            ranges.append(f.ranges)
            labels.append(f.instance)
            poses.append(f.pose)
        return np.stack(ranges), np.stack(labels), np.stack(poses)

    a, b = drive(), drive()
    assert a[0].shape[0] == 60 * 37.5 or a[0].shape[0] > 2000
    for x, y in zip(a, b):
        assert bits(x).tobytes() == bits(y).tobytes()
    # A different seed gives different noise: the comparison above can fail.
    c = urbanscan.Simulator(sc, seed=sc.seed + 1).batch(50)["ranges"]
    assert bits(c).tobytes() != bits(a[0][:50]).tobytes()


def rss_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    pytest.skip("no /proc/self/status")


def test_memory_is_flat_over_a_one_hour_drive():
    sim = urbanscan.Simulator(urbanscan.Scenario.default(), duration=3600.0)
    assert len(sim) == 135_000
    samples = []
    while (b := sim.batch(1024)) is not None:
        assert b["ranges"].shape[1] == sim.beam_count
        samples.append(rss_mb())
    assert sim.position == 135_000
    warm = samples[len(samples) // 10]
    # Flat: after the first tenth, the resident set grows by less than 16 MB (a leak of
    # one frame's arrays per scan would add over 300 MB).
    assert max(samples) - warm < 16, (warm, max(samples), samples[-1])


def test_the_gil_is_released_while_simulating():
    sim = urbanscan.Simulator(urbanscan.Scenario.default())
    done = threading.Event()
    ticks = 0

    def work():
        while sim.batch(512) is not None:
            pass
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    t.join()
    assert ticks > 20, ticks


# --- scenarios -----------------------------------------------------------------------


def check_message(binary, path, *args):
    out = cli(binary, "check", path, *args, ok=False)
    assert out.returncode == 2
    # One line per problem, then the count.
    lines = [l for l in out.stderr.splitlines() if "scenario file(s) invalid" not in l]
    return "\n".join(l.removeprefix("error: ") for l in lines)


@pytest.mark.parametrize(
    "text",
    [
        # A syntax error.
        'Scenario(name: "x", duration: 3.0,, )',
        # Semantic errors on known lines.
        SMALL.read_text().replace("duration: 3.0", "duration: -3.0").replace("Constant(10.0)", "Constant(-10.0)"),
        # An undeclared parameter.
        SMALL.read_text().replace("Constant(8.0)", "Constant($ego.speed)"),
    ],
)
def test_bad_scenario_files_raise_scenario_error_with_the_check_message(binary, tmp_path, text):
    path = tmp_path / "bad.ron"
    path.write_text(text)
    expected = check_message(binary, path)
    assert re.search(r"bad\.ron:\d+", expected), expected
    with pytest.raises(urbanscan.ScenarioError) as e:
        urbanscan.Scenario.load(path)
    assert isinstance(e.value, ValueError)
    assert str(e.value) == expected


def test_a_bad_set_value_raises_with_the_check_message(binary):
    expected = check_message(binary, DEFAULT, "--set", "ego.nope=1")
    with pytest.raises(urbanscan.ScenarioError) as e:
        urbanscan.Scenario.load(DEFAULT, set={"ego.nope": 1.0})
    assert str(e.value) == expected
    with pytest.raises(TypeError):
        urbanscan.Scenario.load(DEFAULT, set={"ego.speed": "fast"})
    with pytest.raises(urbanscan.ScenarioError, match="duration"):
        urbanscan.Simulator(urbanscan.Scenario.load(SMALL), duration=-1.0)
    with pytest.raises(urbanscan.ScenarioError, match="No such file"):
        urbanscan.Scenario.load("/no/such/scenario.ron")


def test_generate_and_from_osm_give_the_cli_text(binary, tmp_path):
    sc = urbanscan.Scenario.generate(3, blocks=(2, 3), traffic="light")
    assert sc.to_ron() == cli(binary, "generate", "--seed", "3", "--blocks", "2x3", "--traffic", "light").stdout
    with pytest.raises(urbanscan.ScenarioError, match="rush"):
        urbanscan.Scenario.generate(3, traffic="rush")
    pbf = ROOT / "assets/helsinki.osm.pbf"
    bbox = (24.935, 60.166, 24.945, 60.171)
    osm = urbanscan.Scenario.from_osm(pbf, seed=2, bbox=bbox, traffic="light")
    out = tmp_path / "osm.ron"
    cli(binary, "import-osm", pbf, "--seed", "2", "--bbox", ",".join(map(str, bbox)), "--traffic", "light",
        "--out", out)
    expected = out.read_text()
    assert osm.to_ron() == expected
    assert osm.duration > 0 and osm.name
    # The text loads back as the same scenario.
    again = urbanscan.Scenario.from_ron(osm.to_ron(), name="again")
    assert again.duration == osm.duration and again.name == osm.name
    assert urbanscan.Scenario.from_ron(again.to_ron()).to_ron() == again.to_ron()
    with pytest.raises(urbanscan.ScenarioError, match="no-such"):
        urbanscan.Scenario.from_osm(ROOT / "assets/no-such.osm.pbf")
    with pytest.raises(urbanscan.ScenarioError, match="finite"):
        urbanscan.Scenario.from_osm(pbf, bbox=(math.nan, 60.1, 24.9, 60.2))
    with pytest.raises(urbanscan.ScenarioError):
        urbanscan.Scenario.generate(1, blocks=(0, 4))


# --- detection -----------------------------------------------------------------------


def test_detector_process_over_the_intel_log_gives_the_cli_registrations(binary, tmp_path):
    out = tmp_path / "detect"
    cli(binary, "detect", "--input", INTEL, "--out", out)
    records = [json.loads(l) for l in (out / "detections.jsonl").read_text().splitlines()]
    det = urbanscan.Detector()
    keys = ["x", "y", "theta", "rmse", "iterations", "converged", "degeneracy", "inlier_fraction",
            "degenerate", "global_alignment"]
    n = 0
    with gzip.open(INTEL, "rt") as f:
        for line, record in zip(f, records, strict=True):
            s = json.loads(line)
            ranges = np.array([math.inf if r is None else r for r in s["ranges"]], dtype=np.float32)
            r = det.process(
                ranges,
                s["angle_min"],
                s["angle_increment"],
                s["stamp"],
                time_increment=s.get("time_increment", 0.0),
                odom=tuple(s["odom"]) if s.get("odom") else None,
                range_min=s["range_min"],
                range_max=s["range_max"],
            )
            assert r["stamp"] == record["stamp"]
            if "registration" not in record:
                assert r["registration"] is None
            else:
                reg = r["registration"]
                for k in keys:
                    assert reg[k] == record["registration"][k], (n, k)
                assert reg["covariance"].tolist() == record["registration"]["covariance"]
            assert len(r["clusters"]["mean"]) == len(record["clusters"])
            assert r["clusters"]["n_points"].tolist() == [c["points"] for c in record["clusters"]]
            labels = [urbanscan.LABELS[c] for c in r["clusters"]["label"]]
            assert labels == [c["label"] for c in record["clusters"]]
            n += 1
    assert n == 910


def test_bad_configs_raise_config_error(tmp_path):
    with pytest.raises(urbanscan.ConfigError, match="nope"):
        urbanscan.Detector({"nope": 1})
    with pytest.raises(urbanscan.ConfigError, match="buffer_size"):
        urbanscan.Detector({"integration": {"buffer_size": 0}})
    bad = tmp_path / "bad.ron"
    bad.write_text("(\n  integration: (\n    buffer_size: 0,\n  ),\n)\n")
    with pytest.raises(urbanscan.ConfigError, match=r"bad\.ron:3"):
        urbanscan.Detector(bad)
    bad.write_text("(integration: (buffer_size: ))")
    with pytest.raises(urbanscan.ConfigError, match=r"bad\.ron:1:"):
        urbanscan.Detector(str(bad))
    with pytest.raises(urbanscan.ConfigError, match="cannot read"):
        urbanscan.Detector("no-such-preset")
    with pytest.raises(TypeError):
        urbanscan.Detector(42)
    assert urbanscan.Detector("paper").config["tracking"]["enabled"] is False
    assert urbanscan.Detector({"tracking": {"enabled": False}}).config["tracking"]["enabled"] is False


def test_wrong_arrays_raise_type_or_value_errors():
    det = urbanscan.Detector()
    good = np.full(181, 5.0, np.float32)
    with pytest.raises(TypeError, match="float32"):
        det.process(good.astype(np.float64), -1.57, 0.0174, 0.0)
    with pytest.raises(TypeError, match="float32"):
        det.process(list(good), -1.57, 0.0174, 0.0)
    with pytest.raises(ValueError, match="1-D"):
        det.process(good.reshape(1, -1), -1.57, 0.0174, 0.0)
    with pytest.raises(ValueError, match="angle_increment"):
        det.process(good, -1.57, 0.0, 0.0)
    with pytest.raises(ValueError, match="angle_min"):
        det.process(good, math.nan, 0.0174, 0.0)
    with pytest.raises(ValueError, match="range_min"):
        det.process(good, -1.57, 0.0174, 0.0, range_min=10.0, range_max=1.0)
    with pytest.raises(ValueError, match="odom"):
        det.process(good, -1.57, 0.0174, 0.0, odom=(0.0, math.inf, 0.0))
    with pytest.raises(ValueError, match="beams"):
        det.process(np.zeros(200_000, np.float32), 0.0, 1e-6, 0.0)
    with pytest.raises(TypeError):
        det.process(good, "left", 0.0174, 0.0)
    # A strided float32 view is accepted and means the same as its copy.
    wide = np.full(362, 5.0, np.float32)
    a = urbanscan.Detector().process(wide[::2], -1.57, 0.0174, 0.0)
    b = urbanscan.Detector().process(np.ascontiguousarray(wide[::2]), -1.57, 0.0174, 0.0)
    assert a["clusters"]["mean"].tolist() == b["clusters"]["mean"].tolist()
    # NaN and negative ranges are no returns (REP 117), not errors.
    det.process(np.array([math.nan, -1.0, 3.0], np.float32), 0.0, 0.01, 1.0)
    with pytest.raises(ValueError, match="at least 1"):
        urbanscan.Simulator(urbanscan.Scenario.load(SMALL)).batch(0)


def test_errors_never_abort_the_interpreter():
    code = (
        "import numpy as np, urbanscan\n"
        "for bad in [np.zeros(3), np.zeros((2, 2), np.float32), None, 'x', np.zeros(0, np.float32)]:\n"
        "    try:\n"
        "        urbanscan.Detector().process(bad, 0.0, 0.1, 0.0)\n"
        "    except (TypeError, ValueError):\n"
        "        pass\n"
        "for bad in [{'nope': 1}, {'integration': 'x'}, 3.5]:\n"
        "    try:\n"
        "        urbanscan.Detector(bad)\n"
        "    except (TypeError, ValueError):\n"
        "        pass\n"
        "print('alive')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "alive", out.stderr


# --- the loop ------------------------------------------------------------------------


def test_run_gives_the_report_of_urbanscan_run(binary, tmp_path):
    out = tmp_path / "run"
    cli(binary, "run", SMALL, "--out", out, "--no-rerun", "--seed", "5")
    expected = json.loads((out / "report.json").read_text())
    got = urbanscan.run(urbanscan.Scenario.load(SMALL), seed=5)
    for report in (expected, got):
        report.pop("timing")
    assert got == expected
    assert got["paper_preset"]["probabilistic"]["tpr"] is not None
    paper = urbanscan.run(urbanscan.Scenario.load(SMALL), config="paper", seed=5)
    assert "paper_preset" not in paper
    assert paper["detector"] == urbanscan.Detector("paper").config


# --- documentation -------------------------------------------------------------------


def test_the_readme_example_runs(tmp_path):
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## From Python", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip(), "the example prints something"


@pytest.mark.parametrize("example", ["dataset_loop.py", "plot_scan.py"])
def test_the_examples_run(tmp_path, example):
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples/python" / example), "--out", str(tmp_path / "scan.png")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip()
