/* Shared by fmi2_me.h and fmi3_me.h (include after stdio.h and stdlib.h). */
/* The calls an importer makes, one name a line, appended to the file
 * $ME_TRACE names (when it is set): the tests check the order of calls
 * the standard prescribes. */
static void trace_(const char *fn) {
    static const char *path;
    static int looked;
    if (!looked) {
        path = getenv("ME_TRACE");
        looked = 1;
    }
    if (!path) return;
    FILE *f = fopen(path, "a");
    if (!f) return;
    fputs(fn, f);
    fputc('\n', f);
    fclose(f);
}
