"""From the load frame to a calibrated ring (the report's Phase 2 plan, Sec. 4.3).

Test records in (:mod:`.records`: the CSV contract, LabVIEW TDMS with ``nptdms``), each sine
dwell reduced to a complex dynamic stiffness (:mod:`.dwell`), the ring's parts identified
from all tests at once with honest uncertainty (:mod:`.identify`), against the radial
stiffness each test set-up has in the report's model (:mod:`.model`, eqs 20 and 42).
:mod:`.synthetic` writes records of a known ring (noise, drift, distortion, a preload) for
tests, benchmarks and the example campaign.
"""

from .dwell import Dwell, reduce_dwell
from .identify import FREE_PARTS, Identification, identify
from .model import TEST_KINDS, TEST_SHUNTS, setup_stiffness
from .files import read_record, read_records
from .records import RECORD_MAX_BYTES, RecordError, LoadRecord

__all__ = ["Dwell", "FREE_PARTS", "Identification", "RECORD_MAX_BYTES", "RecordError",
           "TEST_KINDS", "TEST_SHUNTS", "LoadRecord", "identify", "read_record",
           "read_records", "reduce_dwell", "setup_stiffness"]
