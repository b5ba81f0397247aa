/* A minimal host for an exported controller: one observation per line on stdin (ADELTA_OBS_DIM
 * numbers, as the env gives the plant's observation), one action per line on stdout
 * (ADELTA_N_VARS numbers, physical units). A blank line or "reset" starts a new episode.
 *
 *   sb3-adelta export --algo lspi --env AdaptiveDeltaPendulum-v0 --out export [--numeric fixed]
 *   cc -std=c99 -O2 -Iexport examples/c/main.c export/adelta.c -lm -o controller
 *   printf '0.1 0.0\n0.09 -0.2\n' | ./controller
 *
 * The exported code itself uses no libc; this host uses stdio to talk to a pipe. With the fixed-point
 * build (its header defines ADELTA_OBS_FRAC) the host converts each number to its Q format, round(x * 2^frac),
 * and each action back; the controller sees integers only. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "adelta.h"

#ifdef ADELTA_OBS_FRAC
typedef int32_t value;
static const int obs_frac[ADELTA_OBS_DIM] = ADELTA_OBS_FRAC;
static const int action_frac[ADELTA_N_VARS] = ADELTA_ACTION_FRAC;

static value to_q(double x, int frac) {
    double q = ldexp(x, frac);  /* x * 2^frac, for a negative frac too */
    if (q >= 2147483647.0) return INT32_MAX;  /* saturate, as the formats expect */
    if (q <= -2147483648.0) return INT32_MIN;
    return (value)(q >= 0 ? q + 0.5 : q - 0.5);
}
#define IN(x, i) to_q((x), obs_frac[i])
#define OUT(a, j) ldexp((double)(a), -action_frac[j])
#else
typedef float value;
#define IN(x, i) (x)
#define OUT(a, j) ((double)(a))
#endif

int main(void) {
    adelta_state state;
    value obs[ADELTA_OBS_DIM], action[ADELTA_N_VARS];
    char line[1024];
    adelta_reset(&state);
    while (fgets(line, sizeof line, stdin)) {
        char *p = line, *end;
        int i;
        if (strspn(line, " \t\r\n") == strlen(line) || strncmp(line, "reset", 5) == 0) {
            adelta_reset(&state);
            continue;
        }
        for (i = 0; i < ADELTA_OBS_DIM; ++i) {
            float x = strtof(p, &end);
            if (end == p) {
                fprintf(stderr, "expected %d numbers per line, got: %s", ADELTA_OBS_DIM, line);
                return 1;
            }
            obs[i] = IN(x, i);
            p = end;
        }
        adelta_step(&state, obs, action);
        for (i = 0; i < ADELTA_N_VARS; ++i) printf(i ? " %.9g" : "%.9g", OUT(action[i], i));
        printf("\n");
        fflush(stdout);
    }
    return 0;
}
