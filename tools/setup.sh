#!/usr/bin/env bash
# One-command setup of friction_walk on Debian 12 or 13. Idempotent: each step is skipped when
# what it makes is already there and up to date.
#   1. Debian's ROS 1, PCL, rviz, Xvfb packages (tools/apt-packages.txt), apt-get --no-install-recommends
#   2. .venv from /usr/bin/python3 --system-site-packages (sees Debian's rospy), pinned pip packages
#   3. the catkin workspace .catkin_ws (messages, C++ nodes) built with the venv's python
# Usage: tools/setup.sh            (make setup calls it)
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
say() { printf '\033[1msetup:\033[0m %s\n' "$*"; }

# -- 1. Debian packages -------------------------------------------------------------------------
mapfile -t apt_pkgs < <(grep -vE '^\s*(#|$)' tools/apt-packages.txt)
missing=()
for p in "${apt_pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "setup: need root (or sudo) to install: ${missing[*]}" >&2; exit 1; }
    sudo="sudo"
  fi
  say "installing ${#missing[@]} Debian packages: ${missing[*]}"
  # another apt (an unattended upgrade, a second checkout's setup) may hold dpkg's lock: wait for it
  lock=(-o DPkg::Lock::Timeout=600)
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get "${lock[@]}" update -q
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get "${lock[@]}" install -y -q --no-install-recommends "${missing[@]}"
else
  say "Debian packages present"
fi

# -- 2. Python virtual environment --------------------------------------------------------------
py=/usr/bin/python3
pyver=$($py -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')
if [ ! -x .venv/bin/python ] || ! grep -q "include-system-site-packages = true" .venv/pyvenv.cfg 2>/dev/null \
   || [ "$(.venv/bin/python -c 'import sys; print(sys.base_prefix)')" != "$($py -c 'import sys; print(sys.base_prefix)')" ]; then
  say "creating .venv from $py ($pyver) with system site packages"
  rm -rf .venv
  $py -m venv --system-site-packages .venv
fi
pip=(.venv/bin/python -m pip --disable-pip-version-check)
req_hash=$(cat requirements.txt | sha256sum | cut -c1-16)
if [ "$(cat .venv/.requirements-hash 2>/dev/null)" != "$req_hash" ]; then
  say "installing Python packages (requirements.txt) — a few minutes on a fresh machine"
  torch_pin=$(grep -E '^torch==' requirements.txt)
  if [ "$pyver" != "3.11" ] && ! .venv/bin/python -c 'import torch' 2>/dev/null; then
    # The CPU wheel on this machine's disk is for Python 3.11. Elsewhere (Debian 13: 3.13) try
    # PyTorch's CPU index first; if it cannot be reached, PyPI's build (larger) is taken.
    say "Python $pyver: getting $torch_pin for this interpreter"
    "${pip[@]}" install --timeout 20 --index-url https://download.pytorch.org/whl/cpu "$torch_pin" \
      || "${pip[@]}" install "$torch_pin"
  fi
  "${pip[@]}" install -q -r requirements.txt
  echo "$req_hash" > .venv/.requirements-hash
else
  say "Python packages up to date"
fi
# the library is imported from the source tree (src/), as in catkin's devel space
site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
echo "$root/src" > "$site/friction_walk.pth"

# -- 3. catkin workspace ------------------------------------------------------------------------
ws="$root/.catkin_ws"
mkdir -p "$ws/src"
[ -L "$ws/src/friction_walk" ] || ln -sfn "$root" "$ws/src/friction_walk"
build_files=(CMakeLists.txt package.xml setup.py)
for d in msg srv src test bench; do
  [ -d "$d" ] && while IFS= read -r f; do build_files+=("$f"); done < <(find "$d" -type f \( -name '*.msg' \
    -o -name '*.srv' -o -name '*.cpp' -o -name '*.h' -o -name '*.hpp' \) | sort)
done
build_inputs=$(cat "${build_files[@]}" | sha256sum | cut -c1-16)
if [ "$(cat "$ws/.build-hash" 2>/dev/null)" != "$build_inputs" ] || [ ! -f "$ws/devel/setup.bash" ]; then
  say "building the catkin workspace $ws"
  (
    cd "$ws"
    # catkin's setup files read unset variables
    set +u
    catkin_make -DPYTHON_EXECUTABLE="$root/.venv/bin/python" -DCMAKE_BUILD_TYPE=Release \
      -DCATKIN_ENABLE_TESTING=OFF -j2 >"$ws/build.log" 2>&1 \
      || { tail -40 "$ws/build.log" >&2; echo "setup: catkin_make failed (log: $ws/build.log)" >&2; exit 1; }
  )
  echo "$build_inputs" > "$ws/.build-hash"
else
  say "catkin workspace up to date"
fi
say "done. Run commands through launch_scripts/friction_walk, or: source launch_scripts/env.sh"
