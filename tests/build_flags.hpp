// tests/build_flags.hpp — which instrumented build the tests are compiled into, so that the
// expensive ones can run smaller there. One definition for the scheduler, runtime and sim tests;
// each layer's support header names these in its own namespace.
#pragma once

namespace settee::build_flags {

/// ThreadSanitizer (GCC's and clang's define __SANITIZE_THREAD__): about 10x slower.
#if defined(__SANITIZE_THREAD__)
inline constexpr bool kTsan = true;
#else
inline constexpr bool kTsan = false;
#endif

/// AddressSanitizer: GCC defines __SANITIZE_ADDRESS__, clang 14 only answers __has_feature.
#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kAsan = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool kAsan = true;
#else
inline constexpr bool kAsan = false;
#endif
#else
inline constexpr bool kAsan = false;
#endif

/// The perturbation build (SETTEE_PERTURB): every scheduler synchronisation point may yield,
/// spin or sleep, 10-20x slower on two cores.
#if defined(SETTEE_PERTURB) && SETTEE_PERTURB
inline constexpr bool kPerturb = true;
#else
inline constexpr bool kPerturb = false;
#endif

}  // namespace settee::build_flags
