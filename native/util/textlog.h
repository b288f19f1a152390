/* The texts of one step (the Python physics' list of messages) in a caller's
 * buffer: joined by '\n', each text whole or not at all. The first text that does
 * not fit and every later one are left out, so the buffer holds the first texts in
 * order; every text is counted. Shared by the physics (native/sp_ehsa/absorber.c,
 * native/battery/circuit.c) and the models' glue (native/<model>/model.c).
 */
#ifndef NATIVE_TEXTLOG_H
#define NATIVE_TEXTLOG_H

#include <stddef.h>

/* the longest single text, terminator included (a longer one is left out) */
#define TEXTLOG_TEXT_MAX 320

typedef struct {
    char *buf;          /* the caller's buffer (NULL when size is 0) */
    size_t size;
    size_t len;         /* strlen(buf) */
    int count;          /* texts given, written or not */
    int full;           /* a text has been left out */
    int failed;         /* textlog_join was given a callee's failure */
} TextLog;

/* an empty log over buf[0 .. size) (buf[0] = '\0' when there is room) */
void textlog_open(TextLog *log, char *buf, size_t size);

/* one text, printf-formatted: appended whole (after a '\n' if the log holds text),
 * or left out; counted either way */
void textlog_add(TextLog *log, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* Where a callee may write its own '\n'-joined texts after the log's (the room is
 * *size bytes; 0 when the log is full): the buffer after the text and a separator. */
char *textlog_tail(TextLog *log, size_t *size);

/* Take the n texts a callee wrote at textlog_tail into the log (joined, counted; a
 * note "(k more event texts not written)" when fewer fit). n < 0 (the callee
 * failed, its reason at the tail): the reason alone is left in the buffer, and
 * failed is set. */
void textlog_join(TextLog *log, int n);

#endif /* NATIVE_TEXTLOG_H */
