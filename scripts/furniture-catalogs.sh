# Sourced by the scripts that furnish episodes: sets furniture_catalogs to one `--furniture-catalog PATH`
# pair per Sweet Home 3D catalogue that Debian's sweethome3d-furniture installs (scripts/install-deps.sh).
furniture_catalogs=()
for catalog in /usr/share/sweethome3d/furniture/*.sh3f; do furniture_catalogs+=(--furniture-catalog "$catalog"); done
