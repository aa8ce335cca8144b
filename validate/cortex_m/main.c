/* Harness main and I/O for QEMU: semihosting output, hex float records, stack painting.
 * The generated code is the float build (-DH8_FLOAT); h8h_run_vectors() comes from the
 * vectors.c that validate/test_cortex_m.py writes (inputs only: no expected values). */
#include <stdint.h>

#include "harness.h"

#define SYS_WRITE0 0x04
#define SYS_EXIT 0x18
#define ADP_STOPPED_APPLICATION_EXIT 0x20026
#define ADP_STOPPED_RUNTIME_ERROR 0x20023

static int semihost(int op, const void *arg)
{
    register int r0 __asm("r0") = op;
    register const void *r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void h8h_write(const char *text)
{
    (void)semihost(SYS_WRITE0, text);
}

void h8h_exit(int failed)
{
    (void)semihost(SYS_EXIT, (const void *)(uintptr_t)(failed ? ADP_STOPPED_RUNTIME_ERROR
                                                              : ADP_STOPPED_APPLICATION_EXIT));
    for (;;) {
    }
}

/* One line is buffered and written with a single semihosting call. */
static char line[4096];
static unsigned used;

static void put_char(char c)
{
    if (used + 2 >= sizeof line) {   /* flush a long line in pieces */
        line[used] = '\0';
        h8h_write(line);
        used = 0;
    }
    line[used++] = c;
}

static void put_text(const char *text)
{
    while (*text) put_char(*text++);
}

static void put_hex(uint32_t value)
{
    static const char digits[] = "0123456789abcdef";
    int shift;
    put_char(' ');
    for (shift = 28; shift >= 0; shift -= 4) put_char(digits[(value >> shift) & 0xFu]);
}

static void put_int(int value)
{
    char buffer[12];
    int n = 0;
    unsigned magnitude = value < 0 ? 0u - (unsigned)value : (unsigned)value;
    put_char(' ');
    if (value < 0) put_char('-');
    do {
        buffer[n++] = (char)('0' + magnitude % 10u);
        magnitude /= 10u;
    } while (magnitude);
    while (n) put_char(buffer[--n]);
}

static void flush(void)
{
    line[used] = '\0';
    h8h_write(line);
    used = 0;
}

void h8h_begin(const char *name, int index, int status)
{
    put_text("R ");
    put_text(name);
    put_int(index);
    put_int(status);
}

void h8h_reals(const float *values, int count)
{
    int i;
    for (i = 0; i < count; ++i) {
        union { float f; uint32_t u; } bits;
        bits.f = values[i];
        put_hex(bits.u);
    }
}

void h8h_ints(const int *values, int count)
{
    int i;
    for (i = 0; i < count; ++i) put_hex((uint32_t)values[i]);
}

void h8h_end(void)
{
    put_char('\n');
    flush();
}

float h8h_nan(void)
{
    union { float f; uint32_t u; } bits;
    bits.u = 0x7fc00000u;
    return bits.f;
}

float h8h_inf(void)
{
    union { float f; uint32_t u; } bits;
    bits.u = 0x7f800000u;
    return bits.f;
}

void h8h_fill(float *values, int count)
{
    int i;
    for (i = 0; i < count; ++i) values[i] = h8h_nan();
}

void h8h_fill_int(int *values, int count)
{
    int i;
    for (i = 0; i < count; ++i) values[i] = -999999;
}

/* ---- stack painting: between _sstack and the caller's stack pointer ---- */
extern uint32_t _sstack;
extern uintptr_t h8h_paint_top;
uintptr_t h8h_paint_top;   /* the caller's SP when it called h8h_stack_paint */

/* Naked and in assembly, so that painting itself uses no stack: at entry SP is exactly the
 * caller's; every word from _sstack up to SP gets the pattern. */
__attribute__((naked, noinline)) void h8h_stack_paint(void)
{
    __asm volatile("mov r0, sp\n"
                   "ldr r1, =h8h_paint_top\n"
                   "str r0, [r1]\n"
                   "ldr r1, =_sstack\n"
                   "ldr r2, =0xC5AC5AC5\n"
                   "1:\n"
                   "cmp r1, r0\n"
                   "bhs 2f\n"
                   "str r2, [r1], #4\n"
                   "b 1b\n"
                   "2:\n"
                   "bx lr\n");
}

__attribute__((noinline)) void h8h_stack_report(const char *name)
{
    const uint32_t *p = &_sstack;
    while ((uintptr_t)p < h8h_paint_top && *p == 0xC5AC5AC5u) ++p;
    put_text("S ");
    put_text(name);
    put_int((int)(h8h_paint_top - (uintptr_t)p));
    h8h_end();
}

int main(void)
{
    h8h_write("H8 BEGIN\n");
    h8h_run_vectors();
    h8h_write("H8 END\n");
    return 0;
}
