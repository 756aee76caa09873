# Who signed the message that ends with this field, and its tag (docs/graph.md, "Authentication").
# tag = HMAC-SHA256 under the graph's key over the channel (topic or service, with "/request" or
# "/response"), sender, epoch, counter and the message's serialization up to this field (its
# header's seq as 0: roscpp's publisher overwrites it); a service answer's also covers its
# request's tag. Receivers refuse a wrong tag, an empty one, a
# counter at or below the last they took from (sender, epoch), and an epoch older than the
# sender's newest. Must stay the last field of every message and service part that holds it.
string sender                  # the signing node's name
uint64 epoch                   # the signing process's start (ns since 1970): a restart is newer
uint64 counter                 # 1, 2, ... per sender and epoch, over all its channels
uint8[] tag                    # 32 bytes; empty: unsigned (auth:=false)
