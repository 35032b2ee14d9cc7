#!/usr/bin/env bash
# Build the teaching container from the Dockerfile and check it for real, without a
# Docker engine or an image registry (docs/container.md):
#   1. the base image docker.io/library/debian:bookworm-slim made with debootstrap
#      (its tarball cached, imported once into the containers storage);
#   2. buildah bud --isolation chroot --pull=never --layers (cached layers on a rerun);
#   3. the image's own ENTRYPOINT + CMD started with buildah run (which shares this
#      machine's loopback) on a free port: /liveness and the page answer, and so does
#      the image's HEALTHCHECK command; two sessions solving different cases at once
#      leave the server up, and numba's threading layer is a thread-safe one;
#   4. `transzone export --figure 6 --resolution draft --out /out` in the image writes
#      a PNG into a mounted host folder;
#   5. the server stopped and the working container removed (trap on EXIT), checked;
#      the images of earlier builds pruned.
# It ends with "container-check: N passed, N failed" and exits non-zero on a failure.
# Usage (as root, which also installs debootstrap, buildah and podman if missing):
#   bash scripts/container-check.sh
# Environment: TRANSZONE_CHECK_IMAGE (transzone:check), TRANSZONE_CHECK_CACHE
# (/var/cache/transzone-check: the base tarball), DEBIAN_MIRROR
# (http://deb.debian.org/debian), TRANSZONE_CHECK_TIMEOUT (server start, 180 s).
set -euo pipefail
cd "$(dirname "$0")/.."

IMAGE=${TRANSZONE_CHECK_IMAGE:-transzone:check}
BASE=docker.io/library/debian:bookworm-slim
CACHE=${TRANSZONE_CHECK_CACHE:-/var/cache/transzone-check}
MIRROR=${DEBIAN_MIRROR:-http://deb.debian.org/debian}
START_TIMEOUT=${TRANSZONE_CHECK_TIMEOUT:-180}
TARBALL=$CACHE/debian-bookworm-minbase.tar

STAGE=setup
STAGE_START=0
T_START=$(date +%s.%N)
TIMINGS=()
PASSED=0
WORK=""
CTR=""
MNT=""
SERVER_PID=""
MARKER="TRANSZONE_CHECK_RUN=$$-$(date +%s%N)"

log() { echo "container-check: $*"; }
fail() {
  echo "container-check: FAILED in stage '$STAGE': $*" >&2
  FAILED=1
  exit 1
}
FAILED=0
passed() {
  PASSED=$((PASSED + 1))
  log "passed: $*"
}
elapsed() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }
stage() {
  STAGE=$1
  STAGE_START=$(date +%s.%N)
  log "== $STAGE"
}
stage_done() {
  local t
  t=$(elapsed "$STAGE_START")
  TIMINGS+=("$(printf '  %-34s %8s s%s' "$STAGE" "$t" "${1:+  ($1)}")")
  log "-- $STAGE: $t s${1:+ ($1)}"
}

# Processes started by this check in the container, found by a marker in their
# environment (they are in another mount namespace, and tini moves the server into a
# process group of its own, so neither their root nor our process group finds them).
container_pids() {
  local p
  for p in /proc/[0-9]*; do
    if { tr '\0' '\n' <"$p/environ"; } 2>/dev/null | grep -qx "$MARKER"; then
      echo "${p#/proc/}"
    fi
  done
}

stop_server() {
  local pids
  # TERM to tini and the server (as a container stop does), KILL after 10 s
  pids=$(container_pids)
  if [ -n "$pids" ]; then
    # shellcheck disable=SC2086  # a list of pids
    kill -TERM $pids 2>/dev/null || true
    for _ in $(seq 50); do
      [ -n "$(container_pids)" ] || break
      sleep 0.2
    done
    pids=$(container_pids)
    if [ -n "$pids" ]; then
      echo "container-check: still running after TERM, killed: $pids" >&2
      # shellcheck disable=SC2086
      kill -KILL $pids 2>/dev/null || true
      sleep 0.5
    fi
  fi
  if [ -n "$SERVER_PID" ]; then # buildah run itself
    kill -TERM -- "-$SERVER_PID" 2>/dev/null || true
    wait "$SERVER_PID" 2>/dev/null || true
    SERVER_PID=""
  fi
}

cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  set +e
  stop_server
  if [ -n "$(container_pids)" ]; then
    echo "container-check: processes of the container still running: $(container_pids)" >&2
    rc=1
  fi
  if [ -n "$CTR" ]; then
    buildah umount "$CTR" >/dev/null 2>&1
    buildah rm "$CTR" >/dev/null 2>&1 || {
      echo "container-check: could not remove the working container $CTR" >&2
      rc=1
    }
  fi
  if [ -n "$WORK" ]; then # keep the logs of the last run
    rm -rf "$CACHE/last-run" && mkdir -p "$CACHE/last-run" &&
      cp "$WORK"/*.log "$WORK"/out/*.png "$CACHE/last-run/" 2>/dev/null &&
      log "logs (and PNGs) of this run: $CACHE/last-run/"
    rm -rf "$WORK"
  fi
  if ((${#TIMINGS[@]})); then
    echo "container-check: timings"
    printf '%s\n' "${TIMINGS[@]}"
  fi
  printf '  %-34s %8s s\n' "whole script" "$(elapsed "$T_START")"
  if [ "$rc" -ne 0 ] && [ "$FAILED" -eq 0 ]; then FAILED=1; fi
  # the closing line CI reads: the checks of this script, like a test runner's
  echo "container-check: $PASSED passed, $FAILED failed"
  exit "$rc"
}
trap cleanup EXIT
trap 'fail "interrupted"' INT TERM

# GET a URL on loopback: prints "STATUS SECONDS", the body goes to $2.
http_get() {
  python3 - "$1" "$2" <<'EOF'
import sys, time, urllib.error, urllib.request
url, out = sys.argv[1], sys.argv[2]
t0 = time.perf_counter()
try:
    with urllib.request.urlopen(url, timeout=10) as resp:
        status, body = resp.status, resp.read()
except urllib.error.HTTPError as exc:
    status, body = exc.code, exc.read()
except OSError:
    status, body = 0, b""
open(out, "wb").write(body)
print(status, f"{time.perf_counter() - t0:.3f}")
EOF
}

# ---------------------------------------------------------------- 0. tools
stage "tools"
missing=()
for tool in debootstrap buildah podman python3; do
  command -v "$tool" >/dev/null || missing+=("$tool")
done
if ((${#missing[@]})); then
  [ "$(id -u)" -eq 0 ] || fail "missing ${missing[*]}: install them or run as root"
  log "installing ${missing[*]}"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" fuse-overlayfs uidmap ca-certificates >/dev/null ||
    fail "apt-get install ${missing[*]} failed"
fi
[ "$(id -u)" -eq 0 ] || fail "run as root (buildah --isolation chroot needs it)"
stage_done

# ---------------------------------------------------------------- 1. base image
stage "base image (debootstrap)"
mkdir -p "$CACHE"
if podman image exists "$BASE"; then
  stage_done "already in the containers storage"
else
  if [ ! -s "$TARBALL" ]; then
    root=$(mktemp -d "$CACHE/rootfs.XXXXXX")
    log "debootstrap --variant=minbase bookworm $root $MIRROR"
    debootstrap --variant=minbase bookworm "$root" "$MIRROR" >"$CACHE/debootstrap.log" 2>&1 ||
      fail "debootstrap failed, see $CACHE/debootstrap.log"
    # as in Debian's own image: updates and security fixes, no package lists or debs
    cat >"$root/etc/apt/sources.list" <<EOF
deb $MIRROR bookworm main
deb $MIRROR bookworm-updates main
deb ${MIRROR%/debian}/debian-security bookworm-security main
EOF
    rm -rf "$root"/var/cache/apt/archives/*.deb "$root"/var/lib/apt/lists/*
    tar -C "$root" -c . >"$TARBALL.tmp"
    mv "$TARBALL.tmp" "$TARBALL"
    rm -rf "$root"
  fi
  podman import \
    --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
    --change 'CMD ["bash"]' - "$BASE" <"$TARBALL" >"$CACHE/import.log" 2>&1 ||
    fail "podman import of $TARBALL failed"
  stage_done "$(du -m "$TARBALL" | cut -f1) MiB tarball"
fi

# ---------------------------------------------------------------- 2. build
stage "build (buildah bud)"
build_args=()
# pip in the build must trust the CA this machine trusts (a TLS-inspecting proxy)
ca=${PIP_CERT:-${SSL_CERT_FILE:-/etc/ssl/certs/ca-certificates.crt}}
if [ -r "$ca" ]; then
  build_args+=(-v "$ca:/run/build-ca.crt:ro" --build-arg PIP_CA_BUNDLE=/run/build-ca.crt)
fi
WORK=$(mktemp -d /tmp/transzone-check.XXXXXX)
buildah bud --isolation chroot --pull=never --layers --force-rm --format docker \
  "${build_args[@]}" -t "$IMAGE" . >"$WORK/build.log" 2>&1 || {
  tail -n 40 "$WORK/build.log" >&2
  fail "buildah bud failed (the end of its log is above)"
}
size=$(podman image inspect --format '{{.Size}}' "$IMAGE")
passed "the image builds from the Dockerfile"
stage_done "image $((size / 1048576)) MiB"

# ---------------------------------------------------------------- 3. serve
stage "server start (until /liveness)"
# ENTRYPOINT, CMD, the HEALTHCHECK's test and the user, from the image's own config
python3 - "$WORK" "$IMAGE" <<'EOF'
import json, subprocess, sys
work, image = sys.argv[1:]
cfg = json.loads(subprocess.check_output(
    ["buildah", "inspect", "--type", "image", image]))["Docker"]["config"]
test = (cfg.get("Healthcheck") or {}).get("Test") or []
if not test or test[0] not in ("CMD", "CMD-SHELL"):
    sys.exit("the image has no HEALTHCHECK")
test = test[1:] if test[0] == "CMD" else ["/bin/sh", "-c", test[1]]
for name, words in [("entrypoint", cfg.get("Entrypoint") or []),
                    ("cmd", cfg.get("Cmd") or []), ("healthcheck", test)]:
    open(f"{work}/{name}", "w").write("".join(w + "\0" for w in words))
open(f"{work}/user", "w").write(cfg.get("User") or "root")
EOF
mapfile -d '' -t entrypoint <"$WORK/entrypoint"
mapfile -d '' -t cmd <"$WORK/cmd"
mapfile -d '' -t healthcheck <"$WORK/healthcheck"
((${#cmd[@]})) || fail "the image has no CMD"
CTR=$(buildah from --pull=never --name "transzone-check-$$" "$IMAGE")
MNT=$(buildah mount "$CTR")
user=$(cat "$WORK/user")
uid=$(awk -F: -v u="${user%%:*}" '$1 == u { print $3 }' "$MNT/etc/passwd")
[ -n "$uid" ] || fail "user $user not found in the image"
mkdir -p "$WORK/cache" "$WORK/out"
chown "$uid" "$WORK/cache" "$WORK/out"
PORT=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
# (TINI_SUBREAPER: tini is not PID 1 here, no PID namespace; it still reaps orphans)
run=(buildah run --isolation chroot --env "$MARKER" --env "TRANSZONE_PORT=$PORT"
  --env TINI_SUBREAPER=1)
# The image's command as it is, but on loopback only: the container shares this
# machine's network here, and 0.0.0.0 would listen on all of its interfaces.
log "serving on 127.0.0.1:$PORT: ${entrypoint[*]} ${cmd[*]} --address 127.0.0.1"
setsid "${run[@]}" -v "$WORK/cache:/data/cache" "$CTR" -- \
  "${entrypoint[@]}" "${cmd[@]}" --address 127.0.0.1 >"$WORK/server.log" 2>&1 &
SERVER_PID=$!
deadline=$((SECONDS + START_TIMEOUT))
while :; do
  read -r status secs < <(http_get "http://127.0.0.1:$PORT/liveness" "$WORK/liveness")
  [ "$status" = 200 ] && break
  if ! kill -0 "$SERVER_PID" 2>/dev/null; then
    tail -n 30 "$WORK/server.log" >&2
    fail "the server exited before /liveness answered (its log is above)"
  fi
  if ((SECONDS > deadline)); then
    tail -n 30 "$WORK/server.log" >&2
    fail "no answer on /liveness within $START_TIMEOUT s"
  fi
  sleep 0.5
done
passed "the image's command serves, /liveness answers"
stage_done "port $PORT"

stage "liveness and page"
read -r status secs < <(http_get "http://127.0.0.1:$PORT/liveness" "$WORK/liveness")
[ "$status" = 200 ] || fail "/liveness answered $status"
log "/liveness: $status in $secs s: $(head -c 200 "$WORK/liveness")"
live_secs=$secs
read -r status secs < <(http_get "http://127.0.0.1:$PORT/" "$WORK/page.html")
[ "$status" = 200 ] || fail "GET / answered $status"
grep -qi 'bokeh' "$WORK/page.html" || fail "the page has no Bokeh in it"
grep -qi 'panel' "$WORK/page.html" || fail "the page has no Panel in it"
grep -q 'transzone' "$WORK/page.html" || fail "the page is not the transzone dashboard"
log "GET /: $status in $secs s, $(wc -c <"$WORK/page.html") bytes, Bokeh and Panel markers found"
page_secs=$secs
passed "the page answers with the dashboard"
"${run[@]}" "$CTR" -- "${healthcheck[@]}" >"$WORK/healthcheck.log" 2>&1 || {
  cat "$WORK/healthcheck.log" >&2
  fail "the image's HEALTHCHECK command failed"
}
passed "the image's HEALTHCHECK command"
stage_done "liveness ${live_secs} s, page ${page_secs} s, HEALTHCHECK passed"

stage "two sessions solving at once"
# a class asks for different tracks at the same time (with numba's workqueue
# threading layer, when libgomp1 was missing, that aborted the whole server)
results() {
  "${run[@]}" -v "$WORK/cache:/data/cache" "$CTR" -- transzone cache info 2>/dev/null |
    python3 -c 'import json, sys; print(json.load(sys.stdin)["results"]["entries"])' ||
    echo 0
}
n0=$(results)
pids=()
for q in p=3.0 p=8.0; do
  http_get "http://127.0.0.1:$PORT/?$q" "$WORK/page-$q.html" >"$WORK/get-$q" &
  pids+=($!)
done
wait "${pids[@]}"
for q in p=3.0 p=8.0; do
  read -r status _ <"$WORK/get-$q"
  [ "$status" = 200 ] || fail "GET /?$q answered $status"
done
deadline=$((SECONDS + 180))
while :; do
  if ! kill -0 "$SERVER_PID" 2>/dev/null; then
    tail -n 30 "$WORK/server.log" >&2
    fail "the server died while two sessions solved (its log is above)"
  fi
  n=$(results)
  ((n >= n0 + 2)) && break
  ((SECONDS < deadline)) || fail "the two sessions' results did not reach the cache in 180 s"
  sleep 1
done
read -r status _ < <(http_get "http://127.0.0.1:$PORT/liveness" "$WORK/liveness")
[ "$status" = 200 ] || fail "/liveness answered $status after the two solves"
passed "two sessions solve different cases at once, the server stays up"
# that crash is a race: check the cause directly too
layer=$("${run[@]}" "$CTR" -- python3 -c '
import numba, numpy as np
f = numba.njit(parallel=True)(lambda a: a.sum())
f(np.ones(4))
print(numba.threading_layer())' 2>"$WORK/numba.log") || {
  cat "$WORK/numba.log" >&2
  fail "numba found no thread-safe threading layer in the image"
}
case $layer in
omp | tbb) passed "numba's threading layer is thread-safe ($layer)" ;;
*) fail "numba's threading layer is $layer, not omp or tbb" ;;
esac
stage_done "$((n - n0)) new results in the cache volume, numba layer $layer"

# ---------------------------------------------------------------- 4. export
stage "export in the image"
# exit 3: written, but a case of the figure finished with a non-ok status (its
# message is in the log); the figure is there all the same
rc=0
"${run[@]}" -v "$WORK/out:/out" "$CTR" -- "${entrypoint[@]}" \
  transzone export --figure 6 --resolution draft --out /out >"$WORK/export.log" 2>&1 ||
  rc=$?
cat "$WORK/export.log"
if [ "$rc" -ne 0 ] && [ "$rc" -ne 3 ]; then
  fail "transzone export failed in the image (exit $rc; its log is above)"
fi
if [ "$rc" -eq 3 ]; then log "export exit 3: written, a case not ok (accepted)"; fi
pngs=0
while IFS= read -r -d '' png; do
  [ -s "$png" ] || fail "$(basename "$png") is empty"
  [ "$(head -c 8 "$png" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] ||
    fail "$(basename "$png") has no PNG signature"
  log "exported $(basename "$png"): $(wc -c <"$png") bytes"
  pngs=$((pngs + 1))
done < <(find "$WORK/out" -type f -name '*.png' -print0)
((pngs > 0)) || {
  tail -n 30 "$WORK/export.log" >&2
  fail "transzone export wrote no PNG into the mounted folder"
}
passed "transzone export writes a PNG into a mounted folder"
stage_done "$pngs PNG"

# ---------------------------------------------------------------- 5. stop
stage "stop"
stop_server
[ -z "$(container_pids)" ] || fail "processes of the container still running"
read -r status _ < <(http_get "http://127.0.0.1:$PORT/liveness" "$WORK/liveness")
[ "$status" = 0 ] || fail "something still answers on port $PORT after the stop"
passed "the server stops, nothing of it left running"
buildah umount "$CTR" >/dev/null
buildah rm "$CTR" >/dev/null || fail "could not remove the working container $CTR"
CTR=""
stage_done

# ---------------------------------------------------------------- 6. tidy
stage "tidy the containers storage"
# the images of earlier builds (untagged, unused); the layers of this one stay as the
# cache of the next run
podman image prune -f >/dev/null || log "warning: podman image prune failed"
store=$(podman info --format '{{.Store.GraphRoot}}' 2>/dev/null || echo /var/lib/containers/storage)
stage_done "$(du -sh "$store" 2>/dev/null | cut -f1) in $store"
