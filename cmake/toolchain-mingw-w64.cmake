# toolchain-mingw-w64.cmake — cross-compile settee for 64-bit Windows with Debian's mingw-w64
# (package g++-mingw-w64-x86-64-posix: the posix thread model, which std::thread needs).
#
# Programs are linked with -static so they run under wine (or on Windows) without the mingw
# runtime DLLs next to them. Tests run through CMAKE_CROSSCOMPILING_EMULATOR, scripts/wine-run,
# unless the cache already names another emulator.
#
# Only the mingw sysroot is searched for libraries, headers and packages: the host's /usr/include
# and /usr/lib hold Linux builds that would break the cross build. Host-only header-only
# libraries (Catch2) are made visible by the project itself (tests/CMakeLists.txt).

set(CMAKE_SYSTEM_NAME Windows)
set(CMAKE_SYSTEM_PROCESSOR x86_64)

set(_settee_mingw x86_64-w64-mingw32)
set(CMAKE_C_COMPILER ${_settee_mingw}-gcc-posix)
set(CMAKE_CXX_COMPILER ${_settee_mingw}-g++-posix)
set(CMAKE_RC_COMPILER ${_settee_mingw}-windres)

set(CMAKE_FIND_ROOT_PATH /usr/${_settee_mingw})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# pkg-config must not hand the cross compiler the host's .pc files (libhwloc for Linux).
set(ENV{PKG_CONFIG_LIBDIR} /usr/${_settee_mingw}/lib/pkgconfig)
set(ENV{PKG_CONFIG_PATH} "")

set(CMAKE_EXE_LINKER_FLAGS_INIT "-static")
set(CMAKE_SHARED_LINKER_FLAGS_INIT "-static")

if(NOT DEFINED CMAKE_CROSSCOMPILING_EMULATOR)
    get_filename_component(CMAKE_CROSSCOMPILING_EMULATOR "${CMAKE_CURRENT_LIST_DIR}/../scripts/wine-run" ABSOLUTE)
endif()
