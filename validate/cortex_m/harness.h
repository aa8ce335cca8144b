/* Bare-metal test harness for the generated C on QEMU (MPS2 AN386 / AN385), semihosting I/O.
 * Used by validate/test_cortex_m.py, which generates the test vectors (vectors.c) at run time.
 * Output: one line per record, values as the hexadecimal bit patterns of the floats (exact). */
#ifndef H8H_HARNESS_H
#define H8H_HARNESS_H

#include <stdint.h>

void h8h_write(const char *text);            /* semihosting SYS_WRITE0 */
void h8h_exit(int failed);                   /* semihosting SYS_EXIT: 0 = success */

/* A result line: "R <name> <case> <status> <hex words...>\n". */
void h8h_begin(const char *name, int index, int status);
void h8h_reals(const float *values, int count);
void h8h_ints(const int *values, int count);
void h8h_end(void);

/* Fill outputs with a NaN sentinel (so that untouched outputs are visible). */
void h8h_fill(float *values, int count);
void h8h_fill_int(int *values, int count);
float h8h_nan(void);
float h8h_inf(void);

/* Stack measurement: paint the free stack below the caller, then report the deepest
 * word written since ("S <name> <bytes>\n"). */
void h8h_stack_paint(void);
void h8h_stack_report(const char *name);

/* Provided by the generated vectors.c. */
void h8h_run_vectors(void);

#endif
