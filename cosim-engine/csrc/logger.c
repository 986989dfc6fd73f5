/* The master's fmi2CallbackLogger. FMI 2.0 loggers are printf-style
 * variadic functions, which stable Rust cannot define; this shim formats
 * the message and hands the finished text to Rust (cosim_engine_fmi2_log_sink). */
#include <stdarg.h>
#include <stdio.h>

extern void cosim_engine_fmi2_log_sink(void *env, const char *instance, int status,
                             const char *category, const char *message);

void cosim_engine_fmi2_logger(void *env, const char *instance, int status,
                         const char *category, const char *message, ...) {
    char text[8192];
    va_list args;
    if (message == NULL) {
        text[0] = '\0';
    } else {
        va_start(args, message);
        vsnprintf(text, sizeof text, message, args);
        va_end(args);
    }
    cosim_engine_fmi2_log_sink(env, instance, status, category, text);
}
