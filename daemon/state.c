/* daemon/state.c: the daemon's state, its lifecycle and the removal of objects (see state.h). */
#include "state.h"

#include <stdlib.h>
#include <string.h>
#include <uv.h>

static void smoothing_from_config(struct smooth_config *sc, const struct config *cfg)
{
    smooth_config_default(sc);
    sc->tau_s = cfg->smoothing_ms / 1000.0;
    sc->max_rad_per_s = cfg->max_dps * QUAT_DEG_TO_RAD;
    sc->settle_rad = cfg->settle_rad;
    sc->max_m_per_s = cfg->max_mps;
    sc->settle_m = cfg->settle_m;
    sc->interp_delay_s = cfg->interp_delay_ms / 1000.0;
    sc->interp_delay_auto = cfg->interp_delay_auto;
    sc->delay = (struct delay_params){
        cfg->interp_auto_k, cfg->interp_auto_c, cfg->interp_auto_margin_ms / 1000.0,
        cfg->interp_auto_min_ms / 1000.0, cfg->interp_auto_max_ms / 1000.0};
    sc->max_extrapolate_s = cfg->max_extrapolate_ms / 1000.0;
    sc->default_mode = cfg->mode;
}

/* Logs why a table could not start; returns rc. */
static int failed(struct state *st, const char *what, int rc)
{
    log_write(&st->log, LOG_ERROR, "%s: %s", what, uv_strerror(rc));
    return rc;
}

int state_init(struct state *st, const struct config *cfg, FILE *log_out, uint64_t start_ns)
{
    memset(st, 0, sizeof *st);
    st->cfg = *cfg;
    st->start_ns = start_ns;
    log_init(&st->log, cfg->log_level, log_out);
    stats_init(&st->stats);
    removed_init(&st->removed);
    smoothing_from_config(&st->smooth, cfg);
    tap_table_init(&st->taps, cfg->tap_rate);

    int rc = store_init(&st->store, cfg->max_objects);
    if (rc != 0)
        return failed(st, "object store", rc);
    st->store_ready = true;
    if ((rc = source_table_init(&st->sources, cfg->max_sources, cfg->rate_limit)) != 0)
        return failed(st, "source table", rc);
    st->sources_ready = true;
    if ((rc = cookie_init(&st->cookie)) != 0)
        return failed(st, "cookie key", rc);
    st->cookie_ready = true;
    st->keys_ready = true; /* keyring_close is due even after a failed keyring_init */
    if ((rc = keyring_init(&st->keys, cfg->keys[0] ? cfg->keys : NULL, cfg->anonymous, &st->log)) !=
        0)
        return rc; /* keyring_init said why, naming the file and the line */
    if ((rc = sub_table_init(&st->subs, cfg->max_subscribers)) != 0)
        return failed(st, "subscriber table", rc);
    st->subs_ready = true;
    st->items_cap = cfg->max_request / MSG_BATCH_ITEM_MIN + 1;
    if (st->items_cap > MSG_BATCH_MAX)
        st->items_cap = MSG_BATCH_MAX;
    if ((st->items = calloc(st->items_cap, sizeof *st->items)) == NULL)
        return failed(st, "batch items", UV_ENOMEM);
    if ((st->parse_arena = msg_parse_arena_new(cfg->max_request)) == NULL)
        return failed(st, "parser arena", UV_ENOMEM);
    return 0;
}

void state_close(struct state *st)
{
    free(st->items);
    st->items = NULL;
    st->items_cap = 0;
    msg_parse_arena_free(st->parse_arena);
    st->parse_arena = NULL;
    tree_work_close(&st->tree_work);
    tap_table_close(&st->taps);
    if (st->subs_ready)
        sub_table_close(&st->subs);
    if (st->keys_ready)
        keyring_close(&st->keys);
    if (st->cookie_ready)
        cookie_close(&st->cookie);
    if (st->sources_ready)
        source_table_close(&st->sources);
    if (st->store_ready)
        store_close(&st->store);
    st->subs_ready = st->keys_ready = st->cookie_ready = st->sources_ready = st->store_ready =
        false;
    removed_close(&st->removed);
    merge_close(&st->merge);
}

double state_clock(const struct state *st, uint64_t hrtime_ns)
{
    return (double)(hrtime_ns - st->start_ns) / 1e9;
}

int state_reload(struct state *st)
{
    if (!st->keys.enabled) {
        log_write(&st->log, LOG_INFO, "reload: nothing to reload (no --keys)");
        return 0;
    }
    return keyring_reload(&st->keys, st->cfg.keys, &st->log);
}

/* The settings SIGHUP may change while orientd runs (state_apply_config). */
static const char *const live_settings[] = {
    "mode",
    "smoothing-ms",
    "max-dps",
    "settle-rad",
    "max-mps",
    "settle-m",
    "interp-delay-ms",
    "interp-auto-k",
    "interp-auto-c",
    "interp-auto-margin-ms",
    "interp-auto-min-ms",
    "interp-auto-max-ms",
    "max-extrapolate-ms",
    "object-ttl",
    "sub-timeout",
    "keyframe-ms",
    "rate-limit",
    "tap-rate",
    "log-level",
    "anonymous",
    "keys",
    "snapshot-ms",
    "config",
};

static bool is_live(const char *name)
{
    for (size_t i = 0; i < sizeof live_settings / sizeof live_settings[0]; i++) {
        if (strcmp(live_settings[i], name) == 0)
            return true;
    }
    return false;
}

/* Copies the live settings of fresh into st->cfg, keeping the rest. */
static void copy_live(struct config *cfg, const struct config *fresh)
{
    cfg->mode = fresh->mode;
    cfg->smoothing_ms = fresh->smoothing_ms;
    cfg->max_dps = fresh->max_dps;
    cfg->settle_rad = fresh->settle_rad;
    cfg->max_mps = fresh->max_mps;
    cfg->settle_m = fresh->settle_m;
    cfg->interp_delay_ms = fresh->interp_delay_ms;
    cfg->interp_delay_auto = fresh->interp_delay_auto;
    cfg->interp_auto_k = fresh->interp_auto_k;
    cfg->interp_auto_c = fresh->interp_auto_c;
    cfg->interp_auto_margin_ms = fresh->interp_auto_margin_ms;
    cfg->interp_auto_min_ms = fresh->interp_auto_min_ms;
    cfg->interp_auto_max_ms = fresh->interp_auto_max_ms;
    cfg->max_extrapolate_ms = fresh->max_extrapolate_ms;
    cfg->object_ttl_s = fresh->object_ttl_s;
    cfg->sub_timeout_s = fresh->sub_timeout_s;
    cfg->keyframe_ms = fresh->keyframe_ms;
    cfg->rate_limit = fresh->rate_limit;
    cfg->tap_rate = fresh->tap_rate;
    cfg->log_level = fresh->log_level;
    cfg->snapshot_ms = fresh->snapshot_ms;
    memcpy(cfg->anonymous, fresh->anonymous, sizeof cfg->anonymous);
    memcpy(cfg->config_file, fresh->config_file, sizeof cfg->config_file);
}

unsigned state_apply_config(struct state *st, const struct config *fresh)
{
    unsigned changed = 0;
    bool anonymous = strcmp(st->cfg.anonymous, fresh->anonymous) != 0;
    bool keys_path = strcmp(st->cfg.keys, fresh->keys) != 0;
    for (size_t i = 0; i < config_flag_count(); i++) {
        char was[CONFIG_PERMS_MAX + 1], now[CONFIG_PERMS_MAX + 1];
        if (!config_flag_value(&st->cfg, i, was, sizeof was) ||
            !config_flag_value(fresh, i, now, sizeof now) || strcmp(was, now) == 0)
            continue;
        const char *name = config_flag_name(i);
        bool keys_toggled = strcmp(name, "keys") == 0 && (!st->keys.enabled || !fresh->keys[0]);
        if (is_live(name) && !keys_toggled) {
            log_write(&st->log, LOG_INFO, "reload: --%s %s (was %s)", name, now, was);
            changed++;
        } else {
            log_write(&st->log, LOG_WARN, "reload: --%s %s needs a restart; %s stays", name, now,
                      was);
        }
    }
    copy_live(&st->cfg, fresh);
    smoothing_from_config(&st->smooth, &st->cfg);
    log_set_level(&st->log, st->cfg.log_level);
    source_table_set_rate(&st->sources, st->cfg.rate_limit);
    tap_set_rate(&st->taps, st->cfg.tap_rate);
    if (anonymous && st->keys.enabled)
        (void)keyring_set_anonymous(&st->keys, st->cfg.anonymous, &st->log);
    if (st->keys.enabled && fresh->keys[0]) {
        if (keys_path)
            memcpy(st->cfg.keys, fresh->keys, sizeof st->cfg.keys);
        (void)keyring_reload(&st->keys, st->cfg.keys, &st->log); /* logs; a bad file keeps */
    }
    return changed;
}

int state_get_or_create(struct state *st, const char *name, size_t len, double now,
                        struct store_object **out, bool *created)
{
    int rc = store_get_or_create(&st->store, name, len, now, out, created);
    if (rc == 0 && *created)
        sub_object_added(&st->subs, *out);
    return rc;
}

void state_forget_peer(struct state *st, const struct netaddr *peer)
{
    struct subscriber *sub = sub_find(&st->subs, peer);
    if (sub != NULL) {
        sub_unsubscribe(&st->subs, sub);
    }
    (void)tap_unsubscribe(&st->taps, peer); /* false: it had no tap, which is fine */
}

void state_discard_object(struct state *st, struct store_object *o)
{
    tree_remove(&st->store, o, st->tick + 1); /* it may have joined a parent already */
    sub_object_removed(&st->subs, o);
    store_remove(&st->store, o);
}

void state_remove_object(struct state *st, struct store_object *o, uint64_t tick)
{
    /* Only groups that exist now can have seen the object; a group created later starts with a
     * full frame. A removal the log cannot hold makes the groups' next frames full instead
     * (removed.h), so it is never lost. */
    if (sub_group_count(&st->subs) > 0 && !removed_add(&st->removed, tick, o->name, o->name_len))
        log_write(&st->log, LOG_WARN, "removed %s: not recorded (no memory); full frames follow",
                  o->name);
    tree_remove(&st->store, o, tick);
    sub_object_removed(&st->subs, o);
    store_remove(&st->store, o);
}
