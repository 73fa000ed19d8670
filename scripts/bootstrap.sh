#!/usr/bin/env bash
# Installs what hdrac needs and builds it: Debian packages (apt-get), the Python venv (.venv), then CMake
# with Ninja into build/. Each step checks first and acts only when something is missing or changed, so a
# second run installs nothing and rebuilds nothing. Prints the time each step took.
# `bootstrap.sh --test-venv` makes only the test venv (.venv-test, tests/requirements.txt: Pinocchio for the
# model comparison, ~480 MB), which scripts/test.sh needs and make demo does not.
# `bootstrap.sh --sweep-venv` makes only the sweep venv (.venv-sweep, tools/requirements-sweep.txt: the files
# of example-robot-data, a 131 MB wheel, without its dependencies), which make sweep needs and nothing else.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD

# Debian 12 packages: build (compiler, CMake, Ninja), libraries (Eigen, ODE, Check, yaml-cpp, tinyxml2),
# Java for lcm-gen's Java bindings and lcm-spy, the venv module, iproute2/util-linux for the test namespaces,
# and the benchmark and GUI-test peers (rt-tests, Orocos KDL, Xvfb, ImageMagick, Chromium for the 3D view).
APT_PACKAGES=(build-essential cmake ninja-build pkg-config libeigen3-dev libode-dev check libyaml-cpp-dev
  libtinyxml2-dev libglib2.0-0 default-jdk-headless python3 python3-venv iproute2 util-linux
  rt-tests liborocos-kdl-dev xvfb imagemagick chromium nlohmann-json3-dev clang-14 libclang-rt-14-dev valgrind)

step_ns=0
step() { step_ns=$(date +%s%N); printf '[bootstrap] %-28s ' "$1"; }
done_step() { local ms=$((($(date +%s%N) - step_ns) / 1000000)); printf '%s (%d.%03d s)\n' "$1" $((ms / 1000)) $((ms % 1000)); }

# --- 1. Debian packages -------------------------------------------------------------------------------
step "Debian packages"
missing=()
for p in "${APT_PACKAGES[@]}"; do
  st=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$st" == "install ok installed" ]] || missing+=("$p")
done
if ((${#missing[@]})); then
  if [[ $(id -u) -ne 0 ]]; then
    echo; echo "hdrac: missing Debian packages; as root run: apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq >/dev/null
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  done_step "installed ${missing[*]}"
else
  done_step "all ${#APT_PACKAGES[@]} present"
fi

# --- 2. Python venv ---------------------------------------------------------------------------------------
# venv DIR REQUIREMENTS [NODEPS]: DIR holds exactly the pinned REQUIREMENTS (re-installed when a file
# changes); NODEPS, if given, are installed with --no-deps (used only for the files they ship).
venv() {
  local dir=$1 req=$2 nodeps=${3:-} stamp=$1/.hdrac-requirements
  local files=("$req")
  [[ -n $nodeps ]] && files+=("$nodeps")
  step "Python venv ($dir)"
  if [[ -x $dir/bin/python && -f $stamp ]] && cat "${files[@]}" | cmp -s - "$stamp"; then
    done_step "up to date"
  else
    [[ -x $dir/bin/python ]] || python3 -m venv "$dir"
    "$dir"/bin/python -m pip install -q --disable-pip-version-check -r "$req"
    [[ -z $nodeps ]] || "$dir"/bin/python -m pip install -q --disable-pip-version-check --no-deps -r "$nodeps"
    cat "${files[@]}" > "$stamp"
    done_step "installed $(cat "${files[@]}" | grep -cv '^#') pinned packages"
  fi
}
if [[ ${1:-} == --test-venv ]]; then
  venv .venv-test tests/requirements.txt
  exit 0
fi
if [[ ${1:-} == --sweep-venv ]]; then
  venv .venv-sweep /dev/null tools/requirements-sweep.txt
  exit 0
fi
venv .venv tools/requirements.txt tools/requirements-nodeps.txt
SITE=$(.venv/bin/python -c 'import lcm,os;print(os.path.dirname(os.path.dirname(lcm.__file__)))')

# --- 2b. Ruckig ----------------------------------------------------------------------------------------
# The jerk-limited set-point generator of the `waypoints` trajectory, pinned: its PyPI wheel's static library
# was built with a newer libstdc++ and does not link with Debian 12's GCC 12, so the source archive of the
# same release is built once into .deps/ (CMake finds it there: CMakeLists.txt).
RUCKIG_VERSION=0.19.4
RUCKIG_SHA256=71d003bf0ff9aa0031d4520b0290a5ffa6458149f5afce8be3ed6d6fba49ea64
RUCKIG_PREFIX=$ROOT/.deps/ruckig-$RUCKIG_VERSION
step "Ruckig $RUCKIG_VERSION (.deps/)"
if [[ -f $RUCKIG_PREFIX/lib/cmake/ruckig/ruckig-config.cmake && -f $RUCKIG_PREFIX/lib/libruckig.a ]]; then
  done_step "present"
else
  tmp=$(mktemp -d)
  .venv/bin/python -m pip download -q --disable-pip-version-check --no-binary :all: --no-deps \
    "ruckig==$RUCKIG_VERSION" -d "$tmp" >"$tmp/download.log" 2>&1 || { cat "$tmp/download.log" >&2; exit 1; }
  echo "$RUCKIG_SHA256  $tmp/ruckig-$RUCKIG_VERSION.tar.gz" | sha256sum -c --quiet - ||
    { echo "hdrac: ruckig-$RUCKIG_VERSION.tar.gz does not have the pinned SHA-256" >&2; exit 1; }
  tar -xzf "$tmp/ruckig-$RUCKIG_VERSION.tar.gz" -C "$tmp"
  { cmake -S "$tmp/ruckig-$RUCKIG_VERSION" -B "$tmp/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DBUILD_CLOUD_CLIENT=OFF -DBUILD_PYTHON_MODULE=OFF -DBUILD_EXAMPLES=OFF -DBUILD_TESTS=OFF \
      -DBUILD_SHARED_LIBS=OFF -DCMAKE_POSITION_INDEPENDENT_CODE=ON -DCMAKE_INSTALL_PREFIX="$RUCKIG_PREFIX" &&
    cmake --build "$tmp/build" -j2 && cmake --install "$tmp/build"; } >"$tmp/build.log" 2>&1 ||
    { tail -30 "$tmp/build.log" >&2; exit 1; }
  rm -rf "$tmp"
  done_step "built and installed"
fi

# --- 3. CMake configure -------------------------------------------------------------------------------------
step "CMake configure (build/)"
if [[ -f build/build.ninja ]]; then
  done_step "already configured"   # ninja re-runs CMake itself when a CMakeLists changes
else
  mkdir -p build
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_PREFIX_PATH="$SITE" \
    -DHDRAC_VENV="$ROOT/.venv" >build/.configure.log 2>&1 || { cat build/.configure.log >&2; exit 1; }
  done_step "configured"
fi

# --- 4. Build ----------------------------------------------------------------------------------------------------
# (ninja itself decides what is stale; the globs of lcmtypes/ and tests/data/ are re-checked every time)
step "build"
if ninja -C build >build/.build.log 2>&1; then
  n=$(grep -cE '^\[[0-9]+/[0-9]+\] (Building|Linking|Generating|Creating|Running)' build/.build.log || true)
  if [[ $n -eq 0 ]]; then done_step "nothing to rebuild"; else done_step "built ($n steps)"; fi
else
  echo; tail -50 build/.build.log >&2
  exit 1
fi
