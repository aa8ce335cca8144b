/* Linker script for the QEMU MPS2 boards AN385 (Cortex-M3) / AN386 (Cortex-M4):
 * ZBT SSRAM1 (code) at 0x00000000, 4 MiB; ZBT SSRAM2/3 (data) at 0x20000000, 4 MiB.
 * The vector table sits at address 0 (VTOR reset value). Used by validate/test_cortex_m.py. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(Reset_Handler)

/* Stack: the top 64 KiB of RAM, full descending (the harness paints it to measure use). */
_estack = ORIGIN(RAM) + LENGTH(RAM);
_sstack = _estack - 0x10000;

SECTIONS
{
    .text :
    {
        KEEP(*(.isr_vector))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

    .init_array : { KEEP(*(SORT(.init_array.*))) KEEP(*(.init_array)) } > FLASH
    .fini_array : { KEEP(*(SORT(.fini_array.*))) KEEP(*(.fini_array)) } > FLASH

    _sidata = LOADADDR(.data);
    .data :
    {
        . = ALIGN(4);
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > FLASH

    .bss (NOLOAD) :
    {
        . = ALIGN(4);
        _sbss = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM

    /* newlib's sbrk (nosys) wants these even though nothing allocates */
    end = _ebss;
    _end = _ebss;

    ASSERT(_ebss <= _sstack, "data and bss overlap the stack")
}
