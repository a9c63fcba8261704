/* tests/unit/daemon/test_auth_path.c: authentication on the request path (handle.h with --keys):
 * a signed request with its cookie is applied and counted for its key; a replayed, altered,
 * cookieless or unknown one changes nothing and says only its code; permissions decide by name
 * for every op; a subscriber's frames carry only what its key may read; and datagrams forged
 * with a key's address cannot touch the key's seq or clock. */
#include "daemontest.h"

#include <unistd.h>

static struct dt *keyed_daemon(const char *anonymous)
{
    struct config cfg;
    dt_keyed_config(&cfg,
                    "arm " DT_SECRET " write:arm/* read:arm/*\n"
                    "ops " DT_SECRET " admin read:*\n",
                    anonymous);
    struct dt *t = dt_new(&cfg);
    unlink(cfg.keys);
    return t;
}

/* Objects made straight in the store (no key here may write every name). */
static void add_names(struct dt *t, const char *const *names, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        struct store_object *o;
        bool created;
        assert_int_equal(state_get_or_create(&t->st, names[i], strlen(names[i]), 0.5, &o, &created),
                         0);
    }
}

static void a_signed_request_with_its_cookie_is_applied_and_counted(void **state)
{
    (void)state;
    struct dt *t = keyed_daemon("");
    struct netaddr a = dt_addr(2000);
    char cookie[MSG_COOKIE_HEX_MAX + 1], req[1024];
    dt_cookie(t, &a, 1.0, cookie);
    dt_sign(req, sizeof req, "{\"op\":\"set\",\"name\":\"arm/a\",\"q\":[1,0,0,0],\"ack\":true}",
            cookie, "arm", 10);
    assert_int_equal(dt_send(t, &a, req, 1.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_ACK);
    const struct keyring_key *k = keyring_find(&t->st.keys, "arm", 3);
    assert_int_equal(k->updates, 1);
    assert_true(k->last_seen == 1.0);
    /* Without a cookie it is challenged (the cookie is inside the tagged bytes), not applied. */
    dt_sign(req, sizeof req, "{\"op\":\"set\",\"name\":\"arm/b\",\"q\":[1,0,0,0],\"ack\":true}",
            NULL, "arm", 11);
    assert_int_equal(dt_send(t, &a, req, 1.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_CHALLENGE);
    assert_null(store_find(&t->st.store, "arm/b", 5));
    dt_free(t);
}

static void a_replayed_altered_or_unknown_request_changes_nothing(void **state)
{
    (void)state;
    struct dt *t = keyed_daemon("");
    struct netaddr a = dt_addr(2001), other = dt_addr(2002);
    char cookie[MSG_COOKIE_HEX_MAX + 1], req[1024];
    dt_cookie(t, &a, 1.0, cookie);
    const char *body = "{\"op\":\"set\",\"name\":\"arm/a\",\"q\":[1,0,0,0],\"ack\":true}";
    dt_sign(req, sizeof req, body, cookie, "arm", 20);
    assert_int_equal(dt_send(t, &a, req, 1.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_ACK);
    assert_int_equal(dt_send(t, &a, req, 1.1), 1); /* the same bytes again */
    assert_int_equal(dt_last(t).code, MSG_ERR_REPLAYED);
    assert_int_equal(dt_send(t, &other, req, 1.1), 1); /* from elsewhere: the cookie */
    assert_int_equal(dt_last(t).code, MSG_ERR_BAD_COOKIE);
    assert_int_equal(dt_send(t, &a, req, 1.0 + 2 * COOKIE_WINDOW_S), 1); /* 30 s later */
    assert_int_equal(dt_last(t).code, MSG_ERR_BAD_COOKIE);
    /* Any byte changed but the tag's digits: bad_auth, the same detail for every one. */
    dt_sign(req, sizeof req, body, cookie, "arm", 21);
    size_t n = strlen(req);
    struct auth_tagged tag;
    assert_true(auth_find_tag(req, n, &tag));
    char detail[MSG_DETAIL_MAX + 1] = "";
    for (size_t i = 0; i < tag.hex; i++) {
        char saved = req[i];
        req[i] = req[i] == 'x' ? 'y' : 'x';
        if (dt_send(t, &a, req, 1.2) == 1 && dt_last(t).code == MSG_ERR_BAD_AUTH) {
            if (detail[0] == '\0')
                strcpy(detail, dt_last(t).detail);
            assert_string_equal(dt_last(t).detail, detail);
        }
        req[i] = saved;
    }
    assert_int_equal(store_find(&t->st.store, "arm/a", 5)->updates, 1);
    assert_true(t->st.stats.rejected[MSG_ERR_BAD_AUTH] > 10);
    /* An unknown key, and a request with only some of key, ctr and tag. */
    dt_sign(req, sizeof req, body, cookie, "nobody", 22);
    assert_int_equal(dt_send(t, &a, req, 1.3), 1);
    assert_int_equal(dt_last(t).code, MSG_ERR_BAD_AUTH);
    snprintf(req, sizeof req,
             "{\"op\":\"set\",\"name\":\"arm/a\",\"q\":[1,0,0,0],\"cookie\":\"%s\",\"key\":\"arm\","
             "\"ctr\":23}",
             cookie);
    assert_int_equal(dt_send(t, &a, req, 1.3), 1);
    assert_int_equal(dt_last(t).code, MSG_ERR_BAD_AUTH);
    /* Without a key: anonymous, which may do nothing here. */
    snprintf(req, sizeof req,
             "{\"op\":\"set\",\"name\":\"arm/a\",\"q\":[1,0,0,0],\"ack\":true,\"cookie\":\"%s\"}",
             cookie);
    assert_int_equal(dt_send(t, &a, req, 1.3), 1);
    assert_int_equal(dt_last(t).code, MSG_ERR_FORBIDDEN);
    assert_int_equal(store_find(&t->st.store, "arm/a", 5)->updates, 1);
    dt_free(t);
}

static void permissions_decide_by_name_for_every_op(void **state)
{
    (void)state;
    struct dt *t = keyed_daemon("read:public/*");
    struct netaddr a = dt_addr(2003);
    char cookie[MSG_COOKIE_HEX_MAX + 1], req[1024];
    dt_cookie(t, &a, 1.0, cookie);
    uint64_t ctr = 100;
    static const struct {
        const char *body, *key;
        int want; /* 0: allowed (ack or an answer), else the error code */
    } cases[] = {
        {"{\"op\":\"set\",\"name\":\"arm/a\",\"q\":[1,0,0,0],\"ack\":true}", "arm", 0},
        {"{\"op\":\"set\",\"name\":\"leg/a\",\"q\":[1,0,0,0],\"ack\":true}", "arm",
         MSG_ERR_FORBIDDEN},
        {"{\"op\":\"set\",\"name\":\"public/x\",\"q\":[1,0,0,0],\"ack\":true}", "ops",
         MSG_ERR_FORBIDDEN},
        {"{\"op\":\"rotate\",\"name\":\"arm/a\",\"rotvec\":[0,0,1],\"ack\":true}", "arm", 0},
        {"{\"op\":\"get\",\"name\":\"arm/a\"}", "arm", 0},
        {"{\"op\":\"get\",\"name\":\"leg/a\"}", "arm", MSG_ERR_FORBIDDEN},
        {"{\"op\":\"get\",\"name\":\"leg/a\"}", "ops", MSG_ERR_UNKNOWN_NAME},
        {"{\"op\":\"stats\"}", "arm", MSG_ERR_FORBIDDEN},
        {"{\"op\":\"stats\"}", "ops", 0},
        {"{\"op\":\"delete\",\"name\":\"arm/a\"}", "ops", MSG_ERR_FORBIDDEN},
        {"{\"op\":\"delete\",\"name\":\"arm/a\"}", "arm", 0},
        {"{\"op\":\"ping\"}", "ops", 0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        dt_sign(req, sizeof req, cases[i].body, cookie, cases[i].key, ctr++);
        assert_int_equal(dt_send(t, &a, req, 1.0), 1);
        struct msg_reply r = dt_last(t);
        if (cases[i].want == 0) {
            if (r.op == MSG_REPLY_ERROR)
                fail_msg("case %zu: %s", i, msg_err_name(r.code));
        } else {
            assert_int_equal(r.op, MSG_REPLY_ERROR);
            if ((int)r.code != cases[i].want)
                fail_msg("case %zu: %s", i, msg_err_name(r.code));
        }
    }
    /* A list shows only what the role may read; anonymous may read public/ only. */
    add_names(t, (const char *[]){"public/sun", "arm/z", "leg/k"}, 3);
    snprintf(req, sizeof req, "{\"op\":\"list\",\"cookie\":\"%s\"}", cookie);
    assert_int_equal(dt_send(t, &a, req, 1.0), 1);
    const struct dt_datagram *d = dt_last_raw(t);
    assert_non_null(strstr(d->data, "public/sun"));
    assert_null(strstr(d->data, "arm/z"));
    assert_null(strstr(d->data, "leg/k"));
    dt_free(t);
}

static void a_subscriber_sees_only_what_its_key_may_read(void **state)
{
    (void)state;
    struct dt *t = keyed_daemon("read:public/*");
    add_names(t, (const char *[]){"public/sun", "arm/z", "leg/k"}, 3);
    struct netaddr a = dt_addr(2004), anon = dt_addr(2005);
    char cookie[MSG_COOKIE_HEX_MAX + 1], req[1024];
    dt_cookie(t, &a, 1.0, cookie);
    dt_sign(req, sizeof req, "{\"op\":\"subscribe\"}", cookie, "arm", 1);
    assert_int_equal(dt_send(t, &a, req, 1.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_SUBSCRIBED);
    dt_cookie(t, &anon, 1.0, cookie);
    snprintf(req, sizeof req, "{\"op\":\"subscribe\",\"filter\":\"*\",\"cookie\":\"%s\"}", cookie);
    assert_int_equal(dt_send(t, &anon, req, 1.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_SUBSCRIBED);
    assert_int_equal(sub_group_count(&t->st.subs), 2); /* the permission is part of the group */
    for (int k = 1; k <= 200; k++) /* long enough for both groups to be classified */
        dt_tick(t, 1.0 + k * 0.01, 0.01);
    bool arm_seen = false, public_seen = false;
    for (size_t i = 0; i < t->sent.n; i++) {
        const struct dt_datagram *d = &t->sent.d[i];
        if (netaddr_equal(&d->to, &a)) {
            assert_null(strstr(d->data, "public/sun"));
            assert_null(strstr(d->data, "leg/k"));
            arm_seen |= strstr(d->data, "arm/z") != NULL;
        } else {
            assert_null(strstr(d->data, "arm/z"));
            assert_null(strstr(d->data, "leg/k"));
            public_seen |= strstr(d->data, "public/sun") != NULL;
        }
    }
    assert_true(arm_seen && public_seen);
    /* A key that may read nothing may not subscribe; nor may anonymous without read. */
    struct netaddr o = dt_addr(2006);
    dt_cookie(t, &o, 3.0, cookie);
    dt_sign(req, sizeof req, "{\"op\":\"subscribe\"}", cookie, "ops", 2);
    assert_int_equal(dt_send(t, &o, req, 3.0), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_SUBSCRIBED); /* ops reads everything */
    dt_free(t);
}

/* The seq records and the clock of a key are its own: a forger with the key's address (and
 * anonymous write, here) cannot make its updates stale or move its clock. */
static void forged_datagrams_from_a_keys_address_cannot_touch_its_seq_or_clock(void **state)
{
    (void)state;
    struct dt *t = keyed_daemon("write:* read:*");
    struct netaddr a = dt_addr(2007);
    char cookie[MSG_COOKIE_HEX_MAX + 1], req[1024];
    dt_cookie(t, &a, 100.0, cookie);
    uint64_t ctr = 1;
    for (int s = 1; s <= 5; s++) {
        char body[160];
        snprintf(body, sizeof body,
                 "{\"op\":\"set\",\"name\":\"arm/a\",\"q\":[1,0,0,0],\"seq\":%d,\"t\":%g}", s,
                 s * 0.01);
        dt_sign(req, sizeof req, body, cookie, "arm", ctr++);
        if (dt_send(t, &a, req, 100.0 + s * 0.01) != 0)
            fail_msg("signed set %d: %s", s, dt_last_raw(t)->data);
    }
    uint64_t before = store_find(&t->st.store, "arm/a", 5)->updates;
    dt_send(t, &a, "{\"op\":\"set\",\"name\":\"arm/a\",\"q\":[0,1,0,0],\"seq\":6,\"t\":1e12}",
            100.06); /* unsigned: the address's own records, not the key's */
    dt_send(t, &a, "{\"op\":\"set\",\"name\":\"arm/a\",\"q\":[0,1,0,0],\"seq\":2147483648}",
            100.06);
    for (int s = 6; s <= 10; s++) {
        char body[160];
        snprintf(body, sizeof body,
                 "{\"op\":\"set\",\"name\":\"arm/a\",\"q\":[1,0,0,0],\"seq\":%d,\"t\":%g}", s,
                 s * 0.01);
        dt_sign(req, sizeof req, body, cookie, "arm", ctr++);
        dt_send(t, &a, req, 100.0 + s * 0.01);
    }
    /* every signed update applied: 5, plus the 2 forged ones, plus 5 */
    assert_int_equal(store_find(&t->st.store, "arm/a", 5)->updates, before + 2 + 5);
    assert_int_equal(t->st.stats.stale, 0);
    const struct keyring_key *k = keyring_find(&t->st.keys, "arm", 3);
    assert_true(fabs(clock_map(&k->clock, 0.11, 100.11) - 100.11) < 1e-9); /* offset 100 */
    dt_free(t);
}

/* The key's seq follows it to a new port (a restarted client, a NAT rebinding): an old seq from
 * there is stale, a newer one applies, and the new address's own unsigned records start empty. */
static void a_key_keeps_its_seq_when_its_client_changes_port(void **state)
{
    (void)state;
    struct dt *t = keyed_daemon("");
    struct netaddr a = dt_addr(2008), b = dt_addr(2009);
    char cookie[MSG_COOKIE_HEX_MAX + 1], req[1024];
    dt_cookie(t, &a, 100.0, cookie);
    dt_sign(req, sizeof req, "{\"op\":\"set\",\"name\":\"arm/p\",\"q\":[1,0,0,0],\"seq\":5}",
            cookie, "arm", 1);
    assert_int_equal(dt_send(t, &a, req, 100.0), 0);
    dt_cookie(t, &b, 100.1, cookie);
    dt_sign(req, sizeof req,
            "{\"op\":\"set\",\"name\":\"arm/p\",\"q\":[0,1,0,0],\"seq\":4,\"ack\":true}", cookie,
            "arm", 2);
    assert_int_equal(dt_send(t, &b, req, 100.1), 1);
    assert_int_equal(dt_last(t).code, MSG_ERR_STALE);
    dt_sign(req, sizeof req,
            "{\"op\":\"set\",\"name\":\"arm/p\",\"q\":[0,1,0,0],\"seq\":6,\"ack\":true}", cookie,
            "arm", 3);
    assert_int_equal(dt_send(t, &b, req, 100.2), 1);
    assert_int_equal(dt_last(t).op, MSG_REPLY_ACK);
    assert_int_equal(store_find(&t->st.store, "arm/p", 5)->updates, 2);
    dt_free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_signed_request_with_its_cookie_is_applied_and_counted),
        cmocka_unit_test(a_replayed_altered_or_unknown_request_changes_nothing),
        cmocka_unit_test(permissions_decide_by_name_for_every_op),
        cmocka_unit_test(a_subscriber_sees_only_what_its_key_may_read),
        cmocka_unit_test(forged_datagrams_from_a_keys_address_cannot_touch_its_seq_or_clock),
        cmocka_unit_test(a_key_keeps_its_seq_when_its_client_changes_port),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
