/* Calls the no_std staticlib's check and exits with its result (see src/lib.rs). */
#include <stdio.h>
int xr_nostd_check(void);
int main(void) {
    int r = xr_nostd_check();
    printf("xr_nostd_check: %d\n", r);
    return r;
}
