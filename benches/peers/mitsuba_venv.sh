# Sourced by benches/peers/*.sh: `mitsuba_venv DIR` makes sure DIR is a venv with Mitsuba 3
# and numpy (pip install on first use; the scalar_rgb variant needs no LLVM) and sets $py to
# its python. Needs a `die` function.
mitsuba_venv() {
  local venv=$1
  py="$venv/bin/python"
  if ! "$py" -c "import mitsuba, numpy" 2>/dev/null; then
    echo "installing Mitsuba 3 into $venv (pip install mitsuba numpy)" >&2
    python3 -m venv "$venv" || die "python3 -m venv $venv failed"
    "$venv/bin/pip" install --quiet mitsuba numpy \
      || die "pip could not install mitsuba into $venv (is the package index reachable?)"
  fi
}
