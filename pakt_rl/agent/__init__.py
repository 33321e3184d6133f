"""The learning core: the RLPD agent (:class:`RLPDAgent`, its configuration :class:`RLPDConfig`),
networks, the frozen ResNet-10 encoder, replay buffers, the stored observation fields, the
acting policy and the learned success classifier. ``pakt_rl.agent.RLPDAgent`` is the public
name; the modules hold the rest."""

from pakt_rl.agent.rlpd import RLPDAgent, RLPDConfig

__all__ = ["RLPDAgent", "RLPDConfig"]
