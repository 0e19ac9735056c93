/* A test-only stand-in for Windows' bcryptprimitives.dll, for running the FMUs' Windows DLLs
 * under Wine 8.0 (Debian 12's wine64).
 *
 * Rust's standard library (1.78 and later) gets its random bytes (the keys of HashMap's
 * RandomState) from bcryptprimitives!ProcessPrng, which every Windows 10 and later has, so the
 * FMUs' DLLs import it. Wine 8.0 ships no bcryptprimitives.dll at all (neither a builtin in
 * /usr/lib/x86_64-linux-gnu/wine/x86_64-windows nor a fake DLL in a new prefix's system32;
 * it came with Wine 9), so LoadLibrary of the DLLs fails there with error 126
 * (ERROR_MOD_NOT_FOUND). This DLL exports the one function with the documented signature and
 * fills the buffer from RtlGenRandom (advapi32!SystemFunction036), which Wine 8.0 has.
 *
 * It is never shipped with the FMUs: tests/wine/prefix builds it into target/ and copies it
 * into the test prefix's drive_c/windows/system32 only. Real Windows uses its own DLL.
 *
 *     x86_64-w64-mingw32-gcc -std=c99 -O2 -Wall -Wextra -shared -o bcryptprimitives.dll \
 *         bcryptprimitives.c bcryptprimitives.def -ladvapi32
 */
#define WIN32_LEAN_AND_MEAN
#include <windows.h>

/* RtlGenRandom: declared here, as the Windows SDK names it only in ntsecapi.h. */
BOOLEAN WINAPI SystemFunction036(PVOID buffer, ULONG length);

/* Fills data[0 .. len) with random bytes; TRUE on success (the real function always succeeds).
 * RtlGenRandom takes a 32-bit length, so a larger buffer is filled in pieces. */
__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T len) {
    while (len > 0) {
        ULONG piece = len > 0x40000000u ? 0x40000000u : (ULONG)len;
        if (!SystemFunction036(data, piece))
            return FALSE;
        data += piece;
        len -= piece;
    }
    return TRUE;
}

BOOL WINAPI DllMain(HINSTANCE instance, DWORD reason, LPVOID reserved) {
    (void)instance;
    (void)reason;
    (void)reserved;
    return TRUE;
}
