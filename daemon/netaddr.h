/* daemon/netaddr.h: the daemon's one network-address type: a peer's IPv4 or IPv6 address and
 * port as the socket gave it, with its canonical bytes (for hashing, comparing and cookies), its
 * sockaddr and length (for sending) and its text (for logs). This is the one place that switches
 * on the address family; everything else takes a struct netaddr.
 *
 * The canonical key is family, port, IPv6 scope and address in fixed positions, zero-padded, so
 * two sockaddrs of the same endpoint give the same key whatever their unused bytes hold. An IPv4
 * address and its IPv6-mapped form (::ffff:a.b.c.d) are different endpoints: the socket reports
 * one or the other, consistently. */
#ifndef ORIENTD_NETADDR_H
#define ORIENTD_NETADDR_H

#include <netinet/in.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/socket.h>

/* The canonical bytes: family (2, host order), port (2, network order), scope (4, host order),
 * address (16; IPv4 in the first 4). */
#define NETADDR_KEY_BYTES 24
/* Longest text netaddr_format writes, NUL included: "[" + an IPv6 address (45) + "]:" + a port
 * (5) + NUL. */
#define NETADDR_TEXT_MAX 56

struct netaddr_key {
    uint8_t b[NETADDR_KEY_BYTES];
};

struct netaddr {
    union {
        struct sockaddr sa;
        struct sockaddr_in in4;
        struct sockaddr_in6 in6;
    } u;
    socklen_t len; /* sizeof the sockaddr of its family */
    struct netaddr_key key;
};

/* Fills a from sa (AF_INET or AF_INET6). 0, or UV_EAFNOSUPPORT for NULL or any other family
 * (a is then zeroed). */
int netaddr_set(struct netaddr *a, const struct sockaddr *sa);

/* True if the two are the same endpoint (equal keys). */
bool netaddr_equal(const struct netaddr *a, const struct netaddr *b);
bool netaddr_key_equal(const struct netaddr_key *a, const struct netaddr_key *b);

/* The port, in host byte order. */
uint16_t netaddr_port(const struct netaddr *a);

/* "127.0.0.1" or "[::1]" into buf (at most cap bytes, NUL-terminated); returns its length. */
size_t netaddr_format_host(const struct netaddr *a, char *buf, size_t cap);

/* "127.0.0.1:47800" or "[::1]:47800" into buf (at most cap bytes, NUL-terminated); returns its
 * length. NETADDR_TEXT_MAX bytes always suffice. */
size_t netaddr_format(const struct netaddr *a, char *buf, size_t cap);

#endif /* ORIENTD_NETADDR_H */
