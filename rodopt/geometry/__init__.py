"""Geometry of the rod's centre line and frames, independent of any scene: Euler parameters
and the directors they describe (``quaternion``, 7.132-7.134), and how close a centre line
comes to itself (``self_intersection``)."""
