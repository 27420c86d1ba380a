"""Real time: the sites' per-sample step, packets as bytes, devices, and a UDP loopback.

- `Site`, `MasterSite`, `SlaveSite`, `site_pair` (`telepass.realtime.site`): one `sense` /
  `command` per sample, calling the offline kernel's compiled block functions; `site_pair`
  makes the two sites sharing one session key; `Limits` (watchdog, force and velocity limits,
  non-finite measurements refused).
- `telepass.realtime.codec`: the datagram layout (version 3: HMAC-SHA256 tag, session nonce,
  echoed timestamps; the hello's), `Sender`, `Receiver` (rejects and counts each kind of bad
  datagram: `codec.REJECTIONS`).
- `Device`, `Measurement`, `SimulatedDevice`, `HapticDeviceAdapter`
  (`telepass.realtime.devices`).
- `rehearse`, `replay` (`telepass.realtime.rehearse`): the step API in process, equal to
  `telepass.simulate` bit for bit; the offline kernel over a recorded arrival pattern.
- `run_site`, `Settings` (`telepass.realtime.live`): one site's real-time loop over UDP against
  its peer, after the hello (`telepass.realtime.hello`): what `telepass site` runs.
- `telepass.realtime.loopback`: two `run_site` processes over UDP on 127.0.0.1 at 1 kHz
  (`telepass loopback`).
- dof = 2, 3: `site_nd` (`SiteND`, `site_pair_nd`), `step_nd`, `devices_nd` (`MeasurementND`,
  `SimulatedDeviceND`), `rehearse_nd`; datagrams of version 4 (`codec.layout_nd`).
"""

from telepass.realtime.devices import Device, HapticDeviceAdapter, Measurement, SimulatedDevice
from telepass.realtime.live import Settings, SiteError, run_site
from telepass.realtime.rehearse import InProcessChannel, rehearse, replay
from telepass.realtime.site import (
    Command,
    Limits,
    MasterSite,
    Site,
    SlaveSite,
    StepOrderError,
    site_pair,
)

__all__ = ["Command", "Device", "HapticDeviceAdapter", "InProcessChannel", "Limits",
           "MasterSite", "Measurement", "Settings", "SimulatedDevice", "Site", "SiteError",
           "SlaveSite", "StepOrderError", "rehearse", "replay", "run_site", "site_pair"]
