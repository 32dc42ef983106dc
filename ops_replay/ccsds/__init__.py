"""CCSDS navigation data messages (issue #13): the Tracking Data Message (TDM, CCSDS 503.0-B-2)
and the Orbit Data Messages OEM and OPM (CCSDS 502.0-B-3), read and written in KVN and XML.

A format layer beside the sinks: it may use the numeric core and the products, never the
pipeline or the scenario. Readers return values in SI units (m, s, rad, Hz) with every keyword
kept as written; they raise :class:`~ops_replay.ccsds.common.CcsdsError` (one line naming the
file, the line and the keyword; exit 2) on anything malformed — never a partial read.
"""
