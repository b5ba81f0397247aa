/* A minimal host for an exported controller: one observation per line on stdin (ADELTA_OBS_DIM
 * numbers, as the env gives the plant's observation), one action per line on stdout
 * (ADELTA_N_VARS numbers, physical units). A blank line or "reset" starts a new episode.
 *
 *   sb3-adelta export --algo lspi --env AdaptiveDeltaPendulum-v0 --out export
 *   cc -std=c99 -O2 -Iexport examples/c/main.c export/adelta.c -lm -o controller
 *   printf '0.1 0.0\n0.09 -0.2\n' | ./controller
 *
 * The exported code itself uses no libc; this host uses stdio to talk to a pipe. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "adelta.h"

int main(void) {
    adelta_state state;
    float obs[ADELTA_OBS_DIM], action[ADELTA_N_VARS];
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
            obs[i] = strtof(p, &end);
            if (end == p) {
                fprintf(stderr, "expected %d numbers per line, got: %s", ADELTA_OBS_DIM, line);
                return 1;
            }
            p = end;
        }
        adelta_step(&state, obs, action);
        for (i = 0; i < ADELTA_N_VARS; ++i) printf(i ? " %.9g" : "%.9g", action[i]);
        printf("\n");
        fflush(stdout);
    }
    return 0;
}
