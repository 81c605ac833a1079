#!/usr/bin/env bash
# Usage: test_deb.sh BUILD_DIR SCRATCH_DIR
# Packs the build with CPack, checks it against Debian's conventions (lintian, desktop-file-validate,
# appstreamcli: any error fails), unpacks the .deb into SCRATCH_DIR/root (as dpkg would install it),
# checks its contents and metadata, and runs the installed cubedagger-studio offscreen.
set -euo pipefail
build=$1
scratch=$2
rm -rf "$scratch"
mkdir -p "$scratch/out" "$scratch/root"
fail() { echo "FAIL: $*" >&2; exit 1; }

(cd "$build" && cpack -G DEB -B "$scratch/out" >"$scratch/cpack.log" 2>&1) || { cat "$scratch/cpack.log" >&2; fail "cpack could not build the package"; }
deb=$(ls "$scratch"/out/*.deb 2>/dev/null | head -1)
[ -n "$deb" ] || fail "cpack produced no .deb (see $scratch/cpack.log)"
echo "package: $(basename "$deb") ($(du -h "$deb" | cut -f1))"

info=$(dpkg-deb --info "$deb")
echo "$info" | grep -q "Package: cubedagger-studio" || fail "wrong package name"
echo "$info" | grep -q "Depends:.*libqt6widgets6" || fail "Depends lacks Qt 6 Widgets: $(echo "$info" | grep Depends)"

echo "$info" | grep -q "^ Maintainer: .*@" || fail "no maintainer address"
echo "$info" | grep -q "^ Maintainer: .*localhost" && fail "the maintainer address is at localhost"

# Debian's own checks. lintian runs as an unprivileged user where it can (it refuses nothing as
# root, but warns); errors fail the test, warnings are printed.
command -v lintian >/dev/null || fail "lintian is not installed (scripts/install-deps.sh installs it)"
lintian --fail-on error --no-tag-display-limit "$deb" \
  >"$scratch/lintian.log" 2>&1 || { cat "$scratch/lintian.log" >&2; fail "lintian reports errors"; }
echo "lintian: $(grep -c '^E:' "$scratch/lintian.log" || true) errors, $(grep -c '^W:' "$scratch/lintian.log" || true) warnings"
grep '^[EW]:' "$scratch/lintian.log" || true

dpkg-deb -x "$deb" "$scratch/root"
root=$scratch/root
command -v desktop-file-validate >/dev/null || fail "desktop-file-validate is not installed (desktop-file-utils)"
desktop-file-validate "$root/usr/share/applications/cubedagger-studio.desktop" || fail "the desktop entry does not validate"
command -v appstreamcli >/dev/null || fail "appstreamcli is not installed (appstream)"
metainfo=$(ls "$root"/usr/share/metainfo/*.metainfo.xml 2>/dev/null | head -1)
[ -n "$metainfo" ] || fail "the package has no AppStream metainfo"
appstreamcli validate --no-net --explain "$metainfo" >"$scratch/appstream.log" 2>&1 || {
  if grep -q '^E:' "$scratch/appstream.log"; then cat "$scratch/appstream.log" >&2; fail "the AppStream metainfo has errors"; fi; }
for prog in cubedagger cubedagger-studio; do
  [ -e "$root/usr/share/man/man1/$prog.1.gz" ] || fail "no manual page for $prog"
  zcat "$root/usr/share/man/man1/$prog.1.gz" | grep -q '^\.SH OPTIONS\|^\.SH DESCRIPTION' || fail "the manual page of $prog is empty"
done
for f in usr/share/doc/cubedagger-studio/copyright usr/share/doc/cubedagger-studio/changelog.gz; do
  [ -e "$root/$f" ] || fail "the package lacks $f"
done
for f in usr/bin/cubedagger-studio \
         usr/share/applications/cubedagger-studio.desktop \
         usr/share/icons/hicolor/scalable/apps/cubedagger-studio.svg \
         usr/share/cubedagger-studio/models/pendulum.xml \
         usr/share/cubedagger-studio/models/scoop.xml; do
  [ -e "$root/$f" ] || fail "the package lacks $f"
done
grep -q "^Exec=cubedagger-studio" "$root/usr/share/applications/cubedagger-studio.desktop" || fail "desktop entry has no Exec line"
grep -q "^Icon=cubedagger-studio" "$root/usr/share/applications/cubedagger-studio.desktop" || fail "desktop entry has no Icon line"

# The installed program finds its models in the installed share/ folder (not the source tree):
# run it from a folder outside the tree, with no resource override.
cd "$scratch"
out=$(env -u CUBEDAGGER_RESOURCE_DIR HOME="$scratch" XDG_CONFIG_HOME="$scratch/config" QT_QPA_PLATFORM=offscreen \
      "$root/usr/bin/cubedagger-studio" --offscreen --task pendulum --episodes 1 --evaluate-every 0 \
      --rate 0 --steps 40 --heads 4 --hidden 16,16 2>&1) || { echo "$out" >&2; fail "the installed program failed"; }
echo "$out" | grep -Eq "^0 +teach +40 " || { echo "$out" >&2; fail "no summary of the taught episode"; }
echo "$out" | tail -n 4
