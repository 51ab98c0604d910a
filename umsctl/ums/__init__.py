"""The UMS form of Eq. 1-4 (partition, blocks, f, g, D(g), Eq. 2) and the classification."""

from umsctl.ums.classify import Classification, classify
from umsctl.ums.form import UMSBlocks, UMSForm, actuated_coordinates, resolve_coordinates

__all__ = ["UMSForm", "UMSBlocks", "Classification", "classify", "actuated_coordinates", "resolve_coordinates"]
