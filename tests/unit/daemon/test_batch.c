/* tests/unit/daemon/test_batch.c: batch through the request path (daemontest.h): 200 objects in
 * one datagram for one rate-limit token; each item as if sent alone (its seq, its parent, its
 * errors, by index); valid items applied around invalid ones; when a batch is answered, and the
 * failures cut to one payload. */
#include "daemontest.h"

/* Appends to buf (at *n of cap) with printf formatting. */
__attribute__((format(printf, 4, 5))) static void put(char *buf, size_t cap, size_t *n,
                                                      const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int k = vsnprintf(buf + *n, cap - *n, fmt, ap);
    va_end(ap);
    assert_true(k >= 0 && (size_t)k < cap - *n);
    *n += (size_t)k;
}

/* The ack of a batch, read back with its failures. */
struct batch_ack {
    struct msg_reply r;
    size_t n;
    uint32_t index[MSG_BATCH_MAX];
    enum msg_err code[MSG_BATCH_MAX];
};

static void on_failure(void *ctx, uint32_t index, enum msg_err code)
{
    struct batch_ack *a = ctx;
    a->index[a->n] = index;
    a->code[a->n++] = code;
}

static struct batch_ack *ack_of(const struct dt *t)
{
    static struct batch_ack a;
    memset(&a, 0, sizeof a);
    struct msg_reply_handlers h = {.ctx = &a, .failure = on_failure};
    const struct dt_datagram *d = dt_last_raw(t);
    assert_int_equal(msg_parse_reply(d->data, d->len, &a.r, &h, NULL), MSG_OK);
    assert_int_equal(a.r.op, MSG_REPLY_ACK);
    assert_true(a.r.has_applied);
    return &a;
}

static void two_hundred_objects_in_one_datagram_take_one_rate_limit_token(void **state)
{
    (void)state;
    struct config cfg;
    config_defaults(&cfg);
    cfg.rate_limit = 1; /* a burst of one datagram */
    struct dt *t = dt_new(&cfg);
    static char req[65507];
    size_t n = 0;
    put(req, sizeof req, &n, "{\"op\":\"batch\",\"ack\":true,\"items\":[");
    for (int i = 0; i < 200; i++) {
        put(req, sizeof req, &n,
            "%s{\"op\":\"set\",\"name\":\"p%03d/%s\",\"q\":[1,0,0,0],\"p\":[%d,0,1.5],\"seq\":7}",
            i ? "," : "", i / 2, i % 2 ? "hand" : "head", i);
    }
    put(req, sizeof req, &n, "]}");
    print_message("a batch of 200 set items with positions: %zu bytes\n", n);
    struct netaddr a = dt_addr(100);
    t->sink.proven = true; /* the ack of 200 items is bigger than 3 times nothing */
    assert_int_equal(dt_send(t, &a, req, 1.0), 1);
    struct batch_ack *ack = ack_of(t);
    assert_int_equal(ack->r.applied, 200);
    assert_int_equal(ack->r.failures, 0);
    assert_int_equal(store_count(&t->st.store), 200);
    assert_int_equal(t->st.stats.updates_set, 200);
    assert_int_equal(t->st.stats.batch_items, 200);
    assert_int_equal(t->st.stats.rate_limited, 0);
    assert_int_equal(t->st.stats.requests[MSG_OP_BATCH], 1);
    /* the bucket held one datagram: the next one, at the same instant, is dropped */
    dt_send(t, &a, "{\"op\":\"ping\"}", 1.0);
    assert_int_equal(t->st.stats.rate_limited, 1);
    dt_free(t);
}

static void each_item_is_applied_as_if_alone_and_failures_are_reported_by_index(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    struct netaddr a = dt_addr(101);
    t->sink.proven = true;
    assert_int_equal(dt_send(t, &a,
                             "{\"op\":\"batch\",\"ack\":true,\"id\":3,\"items\":["
                             "{\"op\":\"set\",\"name\":\"root\",\"q\":[1,0,0,0],\"seq\":5},"
                             "{\"op\":\"set\",\"name\":\"bad name\",\"q\":[1,0,0,0]},"
                             "{\"op\":\"set\",\"name\":\"kid\",\"parent\":\"nobody\"},"
                             "{\"op\":\"set\",\"name\":\"kid\",\"p\":[0,1,0],\"parent\":\"root\"},"
                             "{\"op\":\"set\",\"name\":\"root\",\"q\":[0,1,0,0],\"seq\":4},"
                             "{\"op\":\"set\",\"name\":\"root\",\"parent\":\"kid\"},"
                             "{\"op\":\"get\",\"name\":\"root\"},"
                             "{\"op\":\"rotate\",\"name\":\"root\",\"rotvec\":[0,0,1],\"seq\":6},"
                             "{\"op\":\"delete\",\"name\":\"ghost\"},"
                             "{\"op\":\"delete\",\"name\":\"kid\"}]}",
                             1.0),
                     1);
    struct batch_ack *ack = ack_of(t);
    assert_string_equal(ack->r.id.text, "3");
    assert_int_equal(ack->r.applied, 4); /* items 0, 3, 7, 9 */
    assert_int_equal(ack->r.failures, 6);
    static const uint32_t index[] = {1, 2, 4, 5, 6, 8};
    static const enum msg_err code[] = {MSG_ERR_BAD_NAME,  MSG_ERR_UNKNOWN_NAME,
                                        MSG_ERR_STALE,     MSG_ERR_CYCLE,
                                        MSG_ERR_BAD_VALUE, MSG_ERR_UNKNOWN_NAME};
    assert_int_equal(ack->n, 6);
    for (size_t i = 0; i < 6; i++) {
        assert_int_equal(ack->index[i], index[i]);
        assert_int_equal(ack->code[i], code[i]);
    }
    /* the items' own seq: 5 applied, 4 stale, 6 applied; the unknown parent created nothing */
    const struct store_object *root = store_find(&t->st.store, "root", 4);
    assert_non_null(root);
    assert_rot_near(root->target, quat_z(1), 1e-12);
    assert_null(store_find(&t->st.store, "kid", 3)); /* deleted by the last item */
    assert_int_equal(t->st.stats.rejected[MSG_ERR_CYCLE], 1);
    assert_int_equal(t->st.stats.rejected[MSG_ERR_BAD_NAME], 1);
    assert_int_equal(t->st.stats.stale, 1);
    /* and a single datagram later from the same source continues the same seq record */
    assert_int_equal(
        dt_send(t, &a, "{\"op\":\"set\",\"name\":\"root\",\"q\":[1,0,0,0],\"seq\":6,\"ack\":true}",
                1.0),
        1);
    assert_int_equal(dt_last(t).code, MSG_ERR_STALE);
    dt_free(t);
}

/* Without ack, a batch is answered only when an item failed for a reason other than stale. */
static void a_batch_without_ack_is_answered_only_for_a_real_failure(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    struct netaddr a = dt_addr(102);
    assert_int_equal(
        dt_send(t, &a,
                "{\"op\":\"batch\",\"items\":[{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,"
                "0,0],\"seq\":2}]}",
                1.0),
        0);
    assert_int_equal(
        dt_send(t, &a,
                "{\"op\":\"batch\",\"items\":[{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,"
                "0,0],\"seq\":1}]}",
                1.0),
        0); /* stale: silent, as for a single update */
    assert_int_equal(
        dt_send(t, &a,
                "{\"op\":\"batch\",\"items\":[{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,"
                "0,0]},{\"op\":\"delete\",\"name\":\"zz\"}]}",
                1.0),
        1);
    struct batch_ack *ack = ack_of(t);
    assert_int_equal(ack->r.applied, 1);
    assert_int_equal(ack->n, 1);
    assert_int_equal(ack->code[0], MSG_ERR_UNKNOWN_NAME);
    dt_free(t);
}

/* The ack's list of failures is cut to one payload (and, for an address that has not proven
 * itself, 3 times the request, which an item's failure never outgrows: an item is at least 27
 * bytes, its failure at most 30); "failures" still counts them all. */
static void failures_are_cut_to_one_payload(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    struct netaddr a = dt_addr(103);
    static char req[8192];
    size_t n = 0;
    put(req, sizeof req, &n, "{\"op\":\"batch\",\"ack\":true,\"items\":[");
    for (int i = 0; i < 300; i++)
        put(req, sizeof req, &n, "%s{\"op\":\"delete\",\"name\":\"n\"}", i ? "," : "");
    put(req, sizeof req, &n, "]}");
    assert_int_equal(dt_send(t, &a, req, 1.0), 1);
    const struct dt_datagram *d = dt_last_raw(t);
    assert_true(d->len <= MSG_AMPLIFICATION * n && d->len <= t->st.cfg.payload_size);
    struct batch_ack *ack = ack_of(t);
    assert_int_equal(ack->r.failures, 300);
    assert_true(ack->n > 0 && ack->n < 300);
    for (size_t i = 0; i < ack->n; i++) {
        assert_int_equal(ack->index[i], i); /* the first ones, in order */
        assert_int_equal(ack->code[i], MSG_ERR_UNKNOWN_NAME);
    }
    dt_free(t);
}

/* A malformed batch is one error for the datagram, and nothing of it applies. */
static void a_malformed_batch_is_one_error_and_applies_nothing(void **state)
{
    (void)state;
    struct dt *t = dt_new(NULL);
    struct netaddr a = dt_addr(104);
    static const char *const bad[] = {
        "{\"op\":\"batch\"}",
        "{\"op\":\"batch\",\"items\":{}}",
        "{\"op\":\"batch\",\"items\":[]}",
        "{\"op\":\"batch\",\"items\":[{\"op\":\"set\",\"name\":\"a\",\"q\":[1,0,0,0]}],\"ack\":1}",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_int_equal(dt_send(t, &a, bad[i], 1.0), 1);
        assert_int_equal(dt_last(t).op, MSG_REPLY_ERROR);
    }
    assert_int_equal(store_count(&t->st.store), 0);
    dt_free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(two_hundred_objects_in_one_datagram_take_one_rate_limit_token),
        cmocka_unit_test(each_item_is_applied_as_if_alone_and_failures_are_reported_by_index),
        cmocka_unit_test(a_batch_without_ack_is_answered_only_for_a_real_failure),
        cmocka_unit_test(failures_are_cut_to_one_payload),
        cmocka_unit_test(a_malformed_batch_is_one_error_and_applies_nothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
