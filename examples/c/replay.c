/* Replay a simulator run through the xrudder C ABI and check the fin commands bit for bit.
 *
 *   replay GAINS IO_CSV CONTROLLER
 *
 * GAINS is a file written by `xrudder design --export`; IO_CSV the `CONTROLLER.io.csv` that
 * `xrudder simulate SCENARIO --controller CONTROLLER --io-log` wrote (one row per autopilot
 * call); CONTROLLER one of lqr, l1ac, mrac, pid, smc. Each row's measurement, commands and
 * measured fin angles go into xr_autopilot_update (the fin health into
 * xr_autopilot_set_fin_health whenever it changes), and the four fin commands that come out
 * are compared with the logged ones bit for bit (the log prints every double in its shortest
 * round-trip form, so strtod gives back the exact value). Prints the rows compared and the
 * mismatches; exits 0 when there are none, 1 on any mismatch, 2 on a usage, file or ABI error.
 *
 * Build (after scripts/install-ffi.sh PREFIX, or against target/release):
 *   cc -std=c99 -O2 -Wall -Wextra -o replay replay.c -IPREFIX/include \
 *      PREFIX/lib/libxrudder_ffi.a -lpthread -ldl -lm
 */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "xrudder.h"

#define MAX_COLUMNS 64
#define MAX_REPORTED 10

static const char *const CONTROLLERS[] = {"lqr", "l1ac", "mrac", "pid", "smc"};

/* The columns the replay reads, by name. */
enum {
    C_TIME, C_W, C_Q, C_THETA, C_DEPTH, C_V, C_R, C_PSI, C_P, C_PHI, C_DEPTH_CMD, C_HEADING_CMD,
    C_FIN_MEAS1, C_FIN_MEAS2, C_FIN_MEAS3, C_FIN_MEAS4,
    C_HEALTH1, C_HEALTH2, C_HEALTH3, C_HEALTH4,
    C_HEALTH_VALUE1, C_HEALTH_VALUE2, C_HEALTH_VALUE3, C_HEALTH_VALUE4,
    C_FIN_CMD1, C_FIN_CMD2, C_FIN_CMD3, C_FIN_CMD4, C_REJECTED, N_NEEDED
};
static const char *const NEEDED[N_NEEDED] = {
    "time_s", "w_mps", "q_radps", "theta_rad", "depth_m", "v_mps", "r_radps", "psi_rad",
    "p_radps", "phi_rad", "depth_cmd_m", "heading_cmd_rad",
    "fin1_meas_rad", "fin2_meas_rad", "fin3_meas_rad", "fin4_meas_rad",
    "health1", "health2", "health3", "health4",
    "health_value1", "health_value2", "health_value3", "health_value4",
    "fin1_cmd_rad", "fin2_cmd_rad", "fin3_cmd_rad", "fin4_cmd_rad", "measurement_rejected"};

/* Split `line` in place at commas (and the line end); returns the number of fields. */
static int split(char *line, char **fields, int max) {
    int n = 0;
    char *s = line;
    for (;;) {
        if (n == max) return -1;
        fields[n++] = s;
        s += strcspn(s, ",\r\n");
        if (*s != ',') {
            *s = '\0';
            return n;
        }
        *s++ = '\0';
    }
}

static int parse_double(const char *s, double *out) {
    char *end;
    if (*s == '\0') return -1;
    *out = strtod(s, &end);
    return *end == '\0' ? 0 : -1;
}

static uint64_t bits(double x) {
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static uint8_t *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    uint8_t *buf = NULL;
    size_t cap = 0, n = 0;
    if (!f) return NULL;
    for (;;) {
        if (n == cap) {
            uint8_t *b;
            cap = cap ? 2 * cap : 1 << 16;
            b = realloc(buf, cap);
            if (!b) {
                free(buf);
                fclose(f);
                return NULL;
            }
            buf = b;
        }
        {
            size_t got = fread(buf + n, 1, cap - n, f);
            n += got;
            if (got == 0) break;
        }
    }
    if (ferror(f)) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    *len = n;
    return buf;
}

int main(int argc, char **argv) {
    const char *gains_path, *csv_path, *name;
    uint32_t controller = 5;
    uint8_t *gains;
    size_t gains_len = 0, line_cap = 0;
    char *line = NULL;
    char *fields[MAX_COLUMNS];
    int column[N_NEEDED];
    int n_columns, i, code;
    long rows = 0, mismatched_rows = 0, flag_mismatches = 0, reported = 0;
    double period_s = 0.0;
    xr_autopilot *ap = NULL;
    xr_fin_health health[4];
    double last_code[4] = {0, 0, 0, 0}, last_value[4] = {0, 0, 0, 0};
    FILE *csv;

    if (argc != 4) {
        fprintf(stderr, "usage: %s GAINS IO_CSV CONTROLLER (lqr, l1ac, mrac, pid, smc)\n", argv[0]);
        return 2;
    }
    gains_path = argv[1];
    csv_path = argv[2];
    name = argv[3];
    for (i = 0; i < 5; i++)
        if (strcmp(name, CONTROLLERS[i]) == 0) controller = (uint32_t)i;
    if (controller == 5) {
        fprintf(stderr, "replay: unknown controller '%s'\n", name);
        return 2;
    }
    if (xr_abi_version() != XR_ABI_VERSION) {
        fprintf(stderr, "replay: library ABI %u, header ABI %u\n", (unsigned)xr_abi_version(),
                (unsigned)XR_ABI_VERSION);
        return 2;
    }

    gains = read_file(gains_path, &gains_len);
    if (!gains) {
        perror(gains_path);
        return 2;
    }
    code = xr_autopilot_create(gains, gains_len, controller, &ap);
    if (code != XR_OK) {
        char detail[256];
        xr_gains_check(gains, gains_len, detail, sizeof detail);
        fprintf(stderr, "replay: %s: %s (code %d; %s)\n", gains_path, xr_error_text(code),
                (int)code, detail);
        free(gains);
        return 2;
    }
    free(gains);
    xr_autopilot_call_period_s(ap, &period_s);

    csv = fopen(csv_path, "r");
    if (!csv) {
        perror(csv_path);
        xr_autopilot_free(ap);
        return 2;
    }
    if (getline(&line, &line_cap, csv) < 0 ||
        (n_columns = split(line, fields, MAX_COLUMNS)) < 0) {
        fprintf(stderr, "replay: %s: no header line\n", csv_path);
        return 2;
    }
    for (i = 0; i < N_NEEDED; i++) {
        int j;
        column[i] = -1;
        for (j = 0; j < n_columns; j++)
            if (strcmp(fields[j], NEEDED[i]) == 0) column[i] = j;
        if (column[i] < 0) {
            fprintf(stderr, "replay: %s: no column %s\n", csv_path, NEEDED[i]);
            return 2;
        }
    }
    memset(health, 0, sizeof health);

    while (getline(&line, &line_cap, csv) >= 0) {
        double v[N_NEEDED];
        xr_input in;
        xr_output out;
        int changed = 0, differ = 0, k;
        if (split(line, fields, MAX_COLUMNS) != n_columns) {
            fprintf(stderr, "replay: %s: row %ld has a wrong number of fields\n", csv_path, rows + 1);
            return 2;
        }
        for (i = 0; i < N_NEEDED; i++) {
            if (parse_double(fields[column[i]], &v[i]) != 0) {
                fprintf(stderr, "replay: %s: row %ld, %s: not a number: '%s'\n", csv_path,
                        rows + 1, NEEDED[i], fields[column[i]]);
                return 2;
            }
        }
        rows++;

        for (k = 0; k < 4; k++) {
            double c = v[C_HEALTH1 + k], x = v[C_HEALTH_VALUE1 + k];
            if (bits(c) != bits(last_code[k]) || bits(x) != bits(last_value[k])) changed = 1;
            last_code[k] = c;
            last_value[k] = x;
            health[k].state = (uint32_t)c;
            health[k].stuck_angle_rad = c == XR_FIN_STUCK ? x : 0.0;
            health[k].effectiveness = c == XR_FIN_DEGRADED ? x : 1.0;
        }
        if (changed) {
            code = xr_autopilot_set_fin_health(ap, health);
            if (code != XR_OK) {
                fprintf(stderr, "replay: row %ld: set_fin_health: %s\n", rows, xr_error_text(code));
                return 2;
            }
        }

        memset(&in, 0, sizeof in);
        in.w_mps = v[C_W];
        in.q_radps = v[C_Q];
        in.theta_rad = v[C_THETA];
        in.depth_m = v[C_DEPTH];
        in.v_mps = v[C_V];
        in.r_radps = v[C_R];
        in.psi_rad = v[C_PSI];
        in.p_radps = v[C_P];
        in.phi_rad = v[C_PHI];
        in.depth_cmd_m = v[C_DEPTH_CMD];
        in.heading_cmd_rad = v[C_HEADING_CMD];
        in.north_m = 0.0;
        in.east_m = 0.0;
        in.speed_mps = NAN; /* not logged: the envelope's speed check uses the gains' */
        for (k = 0; k < 4; k++) in.fins_measured_rad[k] = v[C_FIN_MEAS1 + k];
        in.fins_measured_valid = 1;

        code = xr_autopilot_update(ap, &in, &out);
        if (code != XR_OK) {
            fprintf(stderr, "replay: row %ld: update: %s\n", rows, xr_error_text(code));
            return 2;
        }
        for (k = 0; k < 4; k++)
            if (bits(out.fins_rad[k]) != bits(v[C_FIN_CMD1 + k])) differ = 1;
        if (((out.status & XR_STATUS_MEASUREMENT_REJECTED) != 0) != (v[C_REJECTED] != 0.0))
            flag_mismatches++;
        if (differ) {
            mismatched_rows++;
            if (reported++ < MAX_REPORTED) {
                printf("mismatch: row %ld (t = %.17g s):", rows, v[C_TIME]);
                for (k = 0; k < 4; k++)
                    printf(" fin%d %.17g (logged %.17g)", k + 1, out.fins_rad[k], v[C_FIN_CMD1 + k]);
                printf("\n");
            }
        }
    }
    free(line);
    fclose(csv);
    xr_autopilot_free(ap);

    printf("replay %s: %ld rows (%ld fin commands) compared bit for bit, call period %.17g s: "
           "%ld rows mismatch, %ld measurement-rejected flags differ\n",
           name, rows, 4 * rows, period_s, mismatched_rows, flag_mismatches);
    if (rows == 0) {
        fprintf(stderr, "replay: %s: no rows\n", csv_path);
        return 1;
    }
    return mismatched_rows == 0 && flag_mismatches == 0 ? 0 : 1;
}
