"""Zenoh access control for the command keys: only the robot computer may publish `cmd/controller`
(and `cmd/safe`), only operator stations `cmd/teleop` and the operator queries; nobody else.

`command_acl(...)` returns the `access_control` block of a zenoh 1.x config (router, or the
robot computer's own peer). Zenoh's semantics (zenoh/src/net/routing/interceptor): a connection
matches every subject whose listed properties it has (a subject with none matches everyone);
within a subject a matching deny rule denies, otherwise the default (`allow`) applies; across the
matched subjects one `allow` suffices. So every identity gets the catch-all deny of `anyone`
plus its own subject, which denies only the other role's keys.
"""

from __future__ import annotations

from collections.abc import Sequence


def _subject(sid: str, cert_common_names: Sequence[str], zids: Sequence[str]) -> dict:
    s: dict = {"id": sid}
    if cert_common_names:
        s["cert_common_names"] = list(cert_common_names)
    if zids:
        s["zids"] = list(zids)
    return s


def command_acl(
    robot: str = "spot",
    controller_cert_cns: Sequence[str] = (),
    teleop_cert_cns: Sequence[str] = (),
    controller_zids: Sequence[str] = (),
    teleop_zids: Sequence[str] = (),
) -> dict:
    """The `access_control` config block guarding `decision/<robot>/cmd/**` and the operator queryables.

    Identify machines by TLS certificate common names (needs mTLS) or, weaker, by zenoh ids.
    """
    if not (controller_cert_cns or controller_zids) or not (teleop_cert_cns or teleop_zids):
        raise ValueError("command_acl needs at least one identity for the controller side and one for teleop")
    p = f"decision/{robot}"
    operator_queries = [f"{p}/supervisor/control", f"{p}/goal"]
    rules = [
        {
            "id": "deny-commands",
            "permission": "deny",
            "flows": ["ingress"],
            "messages": ["put", "delete"],
            "key_exprs": [f"{p}/cmd/**"],
        },
        {
            "id": "deny-operator-queries",
            "permission": "deny",
            "flows": ["ingress"],
            "messages": ["query"],
            "key_exprs": operator_queries,
        },
        {
            "id": "deny-teleop-key",
            "permission": "deny",
            "flows": ["ingress"],
            "messages": ["put", "delete"],
            "key_exprs": [f"{p}/cmd/teleop"],
        },
        {
            "id": "deny-robot-keys",
            "permission": "deny",
            "flows": ["ingress"],
            "messages": ["put", "delete"],
            "key_exprs": [f"{p}/cmd/controller", f"{p}/cmd/safe"],
        },
    ]
    subjects = [
        _subject("robot-computer", controller_cert_cns, controller_zids),
        _subject("operator-station", teleop_cert_cns, teleop_zids),
        {"id": "anyone"},
    ]
    policies = [
        {"id": "everyone", "subjects": ["anyone"], "rules": ["deny-commands", "deny-operator-queries"]},
        {"id": "robot", "subjects": ["robot-computer"], "rules": ["deny-teleop-key"]},
        {"id": "operator", "subjects": ["operator-station"], "rules": ["deny-robot-keys"]},
    ]
    return {"enabled": True, "default_permission": "allow", "rules": rules, "subjects": subjects, "policies": policies}
