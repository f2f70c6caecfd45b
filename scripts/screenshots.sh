#!/usr/bin/env bash
# Screenshots of a recording in rerun's web viewer, as a person opening it sees it (the
# default blueprint that every recording carries), for docs/rerun.md.
#
#   bash scripts/screenshots.sh            # records the default street, then shoots it
#   RRD=urbanscan-out/run.rrd bash scripts/screenshots.sh   # shoots an existing recording
#
# It serves the recording to rerun's web viewer (`rerun --serve-web`, the CLI of
# rerun-sdk==0.36.3, on 127.0.0.1 only) and takes screenshots with headless Chromium
# (Debian's `chromium`: `apt-get install -y chromium`), software-rendered through
# SwiftShader, once the viewer has loaded it.
#
# Environment:
#   RRD        a recording to shoot (one shot, `rerun.png`); without it,
#              the default street is recorded once per shot, for SHOTS' durations
#   URBANSCAN  the binary that records (default: target/release/urbanscan, built if missing)
#   RERUN      the rerun CLI (default: target/pyenv/bin/rerun, else `rerun` on PATH)
#   CHROMIUM   the browser (default: chromium)
#   OUT        where the PNGs go (default: docs/images)
#   SHOTS      space-separated NAME:SECONDS pairs: a recording of SECONDS of the default
#              street, shot at the newest scan the viewer has loaded after HOLD seconds
#              (its last, when HOLD is long enough)
#   SIZE       window size WIDTHxHEIGHT (default 1600x1000)
#   HOLD       seconds the viewer gets to load before each shot (default 240)
set -euo pipefail
cd "$(dirname "$0")/.."

OUT=${OUT:-docs/images}
CHROMIUM=${CHROMIUM:-chromium}
SIZE=${SIZE:-1600x1000}
# The whole default street (the viewer shows the newest scan it has loaded when the shot
# is taken); its first 12 s, with the failed registrations of scans 341 and 374 marked.
SHOTS=${SHOTS:-"rerun-overview:60 rerun-registration-failed:12"}
WEB_PORT=${WEB_PORT:-19090}
GRPC_PORT=${GRPC_PORT:-19876}
HOLD=${HOLD:-240}
HOLD_PORT=${HOLD_PORT:-19091}

if [[ -z "${RERUN:-}" ]]; then
    if [[ -x target/pyenv/bin/rerun ]]; then RERUN=target/pyenv/bin/rerun; else RERUN=rerun; fi
fi
command -v "$RERUN" >/dev/null || { echo "no rerun CLI: pip install rerun-sdk==0.36.3" >&2; exit 2; }
command -v "$CHROMIUM" >/dev/null || { echo "no $CHROMIUM: apt-get install -y chromium" >&2; exit 2; }

scratch=$(mktemp -d)
server=""
holder=""
# The servers run in sessions of their own (setsid), so that stopping one stops the
# process it starts too (the pip `rerun` is a wrapper around the viewer binary).
stop() { if [[ -n "$1" ]]; then kill -- "-$1" 2>/dev/null || true; wait "$1" 2>/dev/null || true; fi; }
cleanup() { stop "$server"; stop "$holder"; rm -rf "$scratch"; }
trap cleanup EXIT

# The viewer's settings and analytics stay in the scratch directory, and off.
export XDG_CONFIG_HOME="$scratch/config" XDG_DATA_HOME="$scratch/data" XDG_CACHE_HOME="$scratch/cache"
"$RERUN" analytics disable >/dev/null 2>&1 || true

wait_port() {
    for _ in $(seq 1 150); do
        if (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; then return 0; fi
        sleep 0.2
    done
    return 1
}

# Chromium's --screenshot fires on the page's load event, long before the viewer (WebAssembly,
# software-rendered) has loaded the recording. A small page on another local port holds the
# viewer in a full-window frame and holds its own load event for HOLD seconds (an image
# that the same server answers late), so the shot shows the settled viewer.
setsid python3 - "$HOLD_PORT" "$HOLD" >"$scratch/hold.log" 2>&1 <<'PY' &
import html, http.server, sys, time, urllib.parse

port, hold = int(sys.argv[1]), float(sys.argv[2])
GIF = bytes.fromhex("47494638396101000100800000000000ffffff21f90401000000002c00000000010001000002024401003b")


class Hold(http.server.BaseHTTPRequestHandler):
    def log_message(self, *args):
        pass

    def do_GET(self):
        url = urllib.parse.urlparse(self.path)
        if url.path == "/hold":
            time.sleep(hold)
            body, kind = GIF, "image/gif"
        else:
            src = urllib.parse.parse_qs(url.query).get("src", [""])[0]
            body = (
                '<!doctype html><html><body style="margin:0;overflow:hidden">'
                f'<iframe src="{html.escape(src)}" style="border:0;width:100vw;height:100vh;display:block"></iframe>'
                '<img src="/hold" alt="" style="position:absolute;width:1px;height:1px;left:0;top:0">'
                "</body></html>"
            ).encode()
            kind = "text/html"
        self.send_response(200)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)


http.server.ThreadingHTTPServer(("127.0.0.1", port), Hold).serve_forever()
PY
holder=$!
wait_port "$HOLD_PORT" || { echo "the holding page did not start" >&2; cat "$scratch/hold.log" >&2; exit 1; }

# shoot NAME RRD: serve RRD to the web viewer, screenshot it into $OUT/NAME.png.
shoot() {
    local name=$1 rrd=$2
    setsid "$RERUN" --serve-web --bind 127.0.0.1 --web-viewer-port "$WEB_PORT" --port "$GRPC_PORT" \
        "$rrd" >"$scratch/serve-$name.log" 2>&1 &
    server=$!
    wait_port "$WEB_PORT" && wait_port "$GRPC_PORT" || {
        echo "the web viewer did not start:" >&2; cat "$scratch/serve-$name.log" >&2; exit 1
    }
    local viewer="http://127.0.0.1:${WEB_PORT}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A${GRPC_PORT}%2Fproxy"
    local src
    src=$(python3 -c 'import sys, urllib.parse; print(urllib.parse.quote(sys.argv[1], safe=""))' "$viewer")
    rm -rf "$scratch/chromium"
    "$CHROMIUM" --headless --no-sandbox \
        --use-angle=swiftshader --enable-unsafe-swiftshader \
        --hide-scrollbars --window-size="${SIZE/x/,}" \
        --user-data-dir="$scratch/chromium" \
        --screenshot="$OUT/$name.png" "http://127.0.0.1:${HOLD_PORT}/?src=${src}" \
        >"$scratch/chromium-$name.log" 2>&1 || {
        echo "chromium failed for $name:" >&2; tail -20 "$scratch/chromium-$name.log" >&2; exit 1
    }
    stop "$server"
    server=""
    echo "$OUT/$name.png"
}

mkdir -p "$OUT"
if [[ -n "${RRD:-}" ]]; then
    [[ -f "$RRD" ]] || { echo "no recording at $RRD" >&2; exit 2; }
    shoot rerun "$RRD"
    exit 0
fi
URBANSCAN=${URBANSCAN:-target/release/urbanscan}
if [[ ! -x "$URBANSCAN" ]]; then
    cargo build --release --bin urbanscan
fi
for shot in $SHOTS; do
    name=${shot%%:*}
    seconds=${shot##*:}
    "$URBANSCAN" run --duration "$seconds" --out "$scratch/out-$name" >"$scratch/run-$name.log"
    shoot "$name" "$scratch/out-$name/run.rrd"
done
