/* Semihosting (ARM's bkpt 0xAB) for qemu-system-arm -semihosting: stdout for
   newlib's printf (_write), the heap for malloc (_sbrk) and the exit status. */
#include <errno.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/stat.h>

#define SYS_OPEN 0x01
#define SYS_WRITE 0x05
#define SYS_EXIT 0x18
#define ADP_STOPPED_APPLICATION_EXIT 0x20026
#define ADP_STOPPED_RUN_TIME_ERROR 0x20023

static int sh_call(int op, void *arg) {
    register int r0 __asm("r0") = op;
    register void *r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static int sh_stdout = -1;

int _write(int fd, const char *buf, int len) {
    (void)fd;
    if (sh_stdout < 0) {
        uint32_t args[3] = {(uint32_t)":tt", 4 /* "w" */, 3};
        sh_stdout = sh_call(SYS_OPEN, args);
    }
    uint32_t args[3] = {(uint32_t)sh_stdout, (uint32_t)buf, (uint32_t)len};
    return len - sh_call(SYS_WRITE, args);
}

__attribute__((noreturn)) void sh_exit(int code) {
    /* qemu exits 0 on ApplicationExit and 1 on anything else */
    sh_call(SYS_EXIT, (void *)(code == 0 ? ADP_STOPPED_APPLICATION_EXIT : ADP_STOPPED_RUN_TIME_ERROR));
    for (;;) {
    }
}

void _exit(int code) {
    sh_exit(code);
    __builtin_unreachable();
}

extern char _heap_start, _heap_limit;
static char *heap_end = &_heap_start;

void *_sbrk(ptrdiff_t incr) {
    if (heap_end + incr > &_heap_limit || heap_end + incr < &_heap_start) {
        errno = ENOMEM;
        return (void *)-1;
    }
    char *prev = heap_end;
    heap_end += incr;
    return prev;
}

int _close(int fd) { (void)fd; return -1; }
int _fstat(int fd, struct stat *st) { (void)fd; st->st_mode = S_IFCHR; return 0; }
int _isatty(int fd) { (void)fd; return 1; }
int _lseek(int fd, int off, int whence) { (void)fd; (void)off; (void)whence; return 0; }
int _read(int fd, char *buf, int len) { (void)fd; (void)buf; (void)len; return 0; }
int _kill(int pid, int sig) { (void)pid; (void)sig; errno = EINVAL; return -1; }
int _getpid(void) { return 1; }

/* Bytes of heap handed out so far (newlib's malloc takes them through _sbrk). */
unsigned long heap_used(void) { return (unsigned long)(heap_end - &_heap_start); }
