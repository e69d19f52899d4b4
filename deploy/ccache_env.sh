# Sourced from the tree's root by deploy/build.sh and deploy/test_sanitize.sh: with ccache
# (installed by deploy/setup.sh), rebuilds and other clones of the tree on this machine reuse
# the objects (paths are hashed relative to the tree). Sets `launcher`, the cmake arguments
# that put ccache in front of the compilers (none without ccache).
launcher=()
if command -v ccache >/dev/null 2>&1; then
  export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
