/* The texts of one step: see textlog.h. */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "textlog.h"

void textlog_open(TextLog *log, char *buf, size_t size)
{
    log->buf = size > 0 ? buf : NULL;
    log->size = log->buf != NULL ? size : 0;
    log->len = 0;
    log->count = 0;
    log->full = 0;
    log->failed = 0;
    if (log->buf != NULL)
        log->buf[0] = '\0';
}

void textlog_add(TextLog *log, const char *fmt, ...)
{
    char text[TEXTLOG_TEXT_MAX];
    va_list ap;
    int n;
    size_t need;

    log->count++;
    va_start(ap, fmt);
    n = vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    if (n < 0 || log->full || log->buf == NULL)
        return;
    need = (size_t)n + (log->len > 0 ? 1 : 0);
    if ((size_t)n >= sizeof text || log->len + need >= log->size) {
        log->full = 1;      /* does not fit whole: left out, counted */
        return;
    }
    if (log->len > 0)
        log->buf[log->len++] = '\n';
    memcpy(log->buf + log->len, text, (size_t)n + 1);
    log->len += (size_t)n;
}

/* where a callee's texts go: after the text and a separator; NULL when there is no
 * room (reads only: the callee's texts may be there already) */
static char *tail_at(const TextLog *log, size_t *size)
{
    size_t at = log->len + (log->len > 0 ? 1 : 0);
    if (log->full || log->buf == NULL || at + 1 >= log->size) {
        *size = 0;
        return NULL;
    }
    *size = log->size - at;
    return log->buf + at;
}

char *textlog_tail(TextLog *log, size_t *size)
{
    char *tail = tail_at(log, size);
    if (tail != NULL)
        tail[0] = '\0';
    return tail;
}

void textlog_join(TextLog *log, int n)
{
    size_t room, k;
    char *tail = tail_at(log, &room);     /* the callee's texts are there: do not clear it */
    int written = 0;

    if (n < 0) {
        if (tail != NULL)
            memmove(log->buf, tail, strlen(tail) + 1);
        else if (log->buf != NULL)
            log->buf[0] = '\0';
        log->len = log->buf != NULL ? strlen(log->buf) : 0;
        log->count = 1;
        log->failed = 1;
        return;
    }
    if (tail != NULL && tail[0] != '\0') {
        written = 1;
        for (k = 0; tail[k]; k++)
            written += tail[k] == '\n';
        if (log->len > 0)
            log->buf[log->len] = '\n';     /* the separator textlog_tail left room for */
        log->len += (log->len > 0 ? 1 : 0) + strlen(tail);
    }
    log->count += n;
    if (written < n) {
        log->full = 0;                      /* the note is short: try to write it */
        textlog_add(log, "(%d more event texts not written)", n - written);
        log->count--;
    }
}
