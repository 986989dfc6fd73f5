#!/bin/sh
# The linker of every x86-64 Linux build of this workspace
# (.cargo/config.toml; rustc calls it as it would call `cc`: the name ends
# in -gcc so that rustc passes it the C compiler driver's arguments).
#
# The shared libraries we ship -- the FMUs' binaries (libwmr_plant.so,
# libwmr_controller.so) and the Python wheel's native module
# (lib_native.so) -- are linked by zig against glibc 2.17's symbol
# versions, the manylinux2014 baseline, so that they load on every Linux
# x86-64 an FMI user still runs. Their Rust code compiles as every other
# crate's does: only the final link differs, so one build serves the tests
# and the packages. zig comes from the pinned venv `cargo xtask` makes
# (target/zigbuild: cargo-zigbuild's `zig cc`, which turns rustc's linker
# arguments into zig's); without that venv, and for everything else (the
# master, the tests, build scripts, proc macros), the system's cc links.
# Packaging checks every shipped library's glibc symbol versions
# (xtask/src/fmu.rs), so a library linked without zig is never shipped.
zig="$(dirname "$0")/../target/zigbuild"
shipped=
take=
for a in "$@"; do
    if [ -n "$take" ]; then
        case "${a##*/}" in
        libwmr_plant.so | libwmr_controller.so | lib_native.so) shipped=1 ;;
        esac
        take=
    fi
    [ "$a" = "-o" ] && take=1
done
if [ -n "$shipped" ] && [ -x "$zig/bin/cargo-zigbuild" ]; then
    export CARGO_ZIGBUILD_ZIG_COMMAND="$zig/bin/python"
    export CARGO_ZIGBUILD_ZIG_COMMAND_ARGS='-m ziglang'
    exec "$zig/bin/cargo-zigbuild" zig cc -- -g -fno-sanitize=all -target x86_64-linux-gnu.2.17 "$@"
fi
exec cc "$@"
