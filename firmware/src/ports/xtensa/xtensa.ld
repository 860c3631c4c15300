/* Memory map of the Xtensa images under qemu-system-xtensa -M sim (-cpu lx106 and
 * -cpu sample_controller): sysrom0 at 0x50000000 holds the reset vector, the vector table,
 * the literal pools, code and constants; sysram0 at 0x60000000 data, bss and the stack.
 * The literal pools (.literal*, and LLVM's .rodata.<function>.literal) come before the
 * code: L32R loads only from lower addresses. */
ENTRY(_ResetVector)

MEMORY
{
    sysrom (rx) : ORIGIN = 0x50000000, LENGTH = 256K
    sysram (rw) : ORIGIN = 0x60000000, LENGTH = 128K
}

_sc_xt_stack_size = 16K;

SECTIONS
{
    .reset : { KEEP(*(.ResetVector.text)) } > sysrom
    .vectors : ALIGN(1024) { KEEP(*(.VectorTable.text)) } > sysrom
    .literal : { *(.literal .literal.* *.literal) } > sysrom
    .text : { *(.text .text.*) } > sysrom
    .rodata : ALIGN(4) { *(.rodata .rodata.*) } > sysrom
    .data : ALIGN(4) { *(.data .data.*) } > sysram
    .bss (NOLOAD) : ALIGN(4) { *(.bss .bss.* COMMON) } > sysram
    .stack (NOLOAD) : ALIGN(16)
    {
        . += _sc_xt_stack_size;
        _sc_xt_stack_top = .;
    } > sysram
}
