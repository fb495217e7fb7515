/* The golden-hash check from C: loads the benchmark policy image, runs the
 * 1,500 ticks of firmware-core's golden benchmark with the same perturbed
 * observations, and prints the FNV-1a hash of every command, which must be
 * firmware-core/tests/golden-hash.txt. It also checks that bad input gets
 * its status code: a truncated image, a short output array, a NaN sensor
 * value, an unloaded core.
 *
 *   golden IMAGE   (exit 0 and the hash on stdout, or exit 1 and the reason) */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mpcore.h"

static MpCore core; /* static storage: zero-initialised, 30 KiB */

/* The benchmark's portable noise (core_fixtures::noise). */
static float noise(uint32_t seed) {
  uint32_t x = seed * 0x9E3779B9u + 0x7F4A7C15u;
  x ^= x << 13;
  x ^= x >> 17;
  x ^= x << 5;
  return (float)(x >> 8) / (float)(1u << 23) - 1.0f;
}

static uint64_t fnv_word(uint64_t hash, uint32_t word) {
  for (int i = 0; i < 4; ++i) {
    hash ^= (uint64_t)((word >> (8 * i)) & 0xFFu);
    hash *= 0x00000100000001B3ull;
  }
  return hash;
}

static uint32_t bits(float f) {
  uint32_t u;
  memcpy(&u, &f, sizeof u);
  return u;
}

static int expect(MpStatus got, MpStatus want, const char *what) {
  if (got != want) {
    fprintf(stderr, "%s: got %d (%s), expected %d (%s)\n", what, (int)got,
            mp_status_message((int32_t)got), (int)want, mp_status_message((int32_t)want));
    return 0;
  }
  return 1;
}

int main(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: %s IMAGE\n", argv[0]);
    return 2;
  }
  FILE *f = fopen(argv[1], "rb");
  if (!f) {
    perror(argv[1]);
    return 1;
  }
  static uint8_t image[65536];
  size_t len = fread(image, 1, sizeof image, f);
  fclose(f);

  MpDesired out[MP_MAX_DOFS];
  MpTickInfo info;
  int ok = 1;
  ok &= expect(mp_core_tick(&core, NULL, out, MP_MAX_DOFS, &info), MP_STATUS_NOT_LOADED,
               "tick before load");
  ok &= expect(mp_core_load(&core, image, 3), MP_STATUS_IMAGE_TRUNCATED_HEADER, "truncated image");
  ok &= expect(mp_core_load(NULL, image, len), MP_STATUS_NULL_ARGUMENT, "null core");
  ok &= expect(mp_core_load(&core, image, len), MP_STATUS_OK, "load");
  if (!ok) return 1;

  MpCoreInfo shape;
  ok &= expect(mp_core_info(&core, &shape), MP_STATUS_OK, "info");
  if (!ok || shape.dofs != 7 || shape.kernels != 31 || shape.coupling_kernels != 13 ||
      shape.ext_dims != 3) {
    fprintf(stderr, "unexpected shape %u x %u, %u coupling x %u\n", shape.dofs, shape.kernels,
            shape.coupling_kernels, shape.ext_dims);
    return 1;
  }
  ok &= expect(mp_core_tick(&core, NULL, out, 6, &info), MP_STATUS_OUTPUT_TOO_SHORT,
               "output shorter than the dofs");

  uint64_t hash = 0xCBF29CE484222325ull;
  for (uint32_t t = 0; t < 1500; ++t) {
    MpObservation o;
    ok &= expect(mp_core_expected_external(&core, &o), MP_STATUS_OK, "expected external");
    for (uint32_t i = 0; i < MP_MAX_EXT_DIMS; ++i) {
      o.position[i] += 0.02f * noise(t * 7 + i);
      o.velocity[i] += 0.1f * noise(t * 13 + i + 3);
    }
    ok &= expect(mp_core_tick(&core, &o, out, MP_MAX_DOFS, &info), MP_STATUS_OK, "tick");
    if (!ok) return 1;
    for (uint32_t d = 0; d < shape.dofs; ++d) {
      hash = fnv_word(hash, bits(out[d].position));
      hash = fnv_word(hash, bits(out[d].velocity));
      hash = fnv_word(hash, bits(out[d].acceleration));
    }
  }

  /* A NaN from the sensor is refused and reported, and the commands stay finite. */
  ok &= expect(mp_core_reset(&core), MP_STATUS_OK, "reset");
  MpObservation bad;
  ok &= expect(mp_core_expected_external(&core, &bad), MP_STATUS_OK, "expected external");
  ok &= expect(mp_core_tick(&core, &bad, out, MP_MAX_DOFS, &info), MP_STATUS_OK, "tick");
  ok &= expect(mp_core_expected_external(&core, &bad), MP_STATUS_OK, "expected external");
  bad.position[0] = NAN;
  ok &= expect(mp_core_tick(&core, &bad, out, MP_MAX_DOFS, &info), MP_STATUS_OK, "tick with NaN");
  if (info.observation != MP_OBSERVATION_STATUS_REJECTED || !isfinite(out[0].position)) {
    fprintf(stderr, "a NaN observation was not refused (status %d)\n", (int)info.observation);
    return 1;
  }
  if (!ok) return 1;
  printf("%016llx\n", (unsigned long long)hash);
  return 0;
}
