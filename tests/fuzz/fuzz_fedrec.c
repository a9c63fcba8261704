/* tests/fuzz/fuzz_fedrec.c: the libFuzzer target for fedrec_decode, the daemon's call on every
 * record another daemon (or anyone with access to NATS) publishes, on an exact-size heap buffer.
 * A record that decodes must encode and decode again to the same record, bit for bit, and its
 * name must go to a subject key and back. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fedrec.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void same_record(const struct fedrec *a, const struct fedrec *b)
{
    if (a->name_len != b->name_len || memcmp(a->name, b->name, a->name_len) != 0 ||
        a->deleted != b->deleted || a->stamp_us != b->stamp_us || a->origin != b->origin ||
        a->oseq != b->oseq)
        abort();
    if (a->deleted)
        return;
    if (memcmp(&a->q, &b->q, sizeof a->q) != 0 || a->has_p != b->has_p ||
        (a->has_p && memcmp(&a->p, &b->p, sizeof a->p) != 0) || a->parent_len != b->parent_len ||
        memcmp(a->parent, b->parent, a->parent_len) != 0 || a->mode != b->mode ||
        a->teleport != b->teleport || a->t_us != b->t_us || a->smoothing.tau != b->smoothing.tau ||
        a->smoothing.delay != b->smoothing.delay)
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *buf = malloc(size ? size : 1); /* exact size: an over-read is caught */
    if (buf == NULL)
        return 0;
    memcpy(buf, data, size);
    struct fedrec r, again;
    const char *why = NULL;
    if (fedrec_decode(buf, size, &r, &why)) {
        char out[FEDREC_MAX];
        size_t n = fedrec_encode(out, sizeof out, &r);
        if (n == 0 || !fedrec_decode(out, n, &again, &why))
            abort();
        same_record(&r, &again);
        char key[FEDREC_KEY_MAX + 1], name[MSG_NAME_MAX + 1];
        size_t k = fedrec_key_of(r.name, r.name_len, key);
        if (fedrec_name_of(key, k, name) != r.name_len || memcmp(name, r.name, r.name_len) != 0)
            abort();
    } else if (why == NULL) {
        abort(); /* every refusal says why */
    }
    /* any bytes as a key: a name comes back only for a key of a valid name */
    char name[MSG_NAME_MAX + 1], key[FEDREC_KEY_MAX + 1];
    size_t n = fedrec_name_of(buf, size, name);
    if (n > 0 && (fedrec_key_of(name, n, key) != size || memcmp(key, buf, size) != 0))
        abort();
    free(buf);
    return 0;
}
