# Sourced by the scripts that run the eight shared floors: `floors_setup DEFAULT_WORK [WORK]` sets
# `work` (made) and `floors`, builds rfslam, or exits with SKIPPED when the shared floors are absent.
floors_setup() {
  cd "$(dirname "${BASH_SOURCE[0]}")/.."
  work=${2:-$1}
  floors=../shared/data/ilc20
  [ -d "$floors" ] || { echo "SKIPPED: $floors is not present"; exit 0; }
  cargo build --release -q
  mkdir -p "$work"
}
