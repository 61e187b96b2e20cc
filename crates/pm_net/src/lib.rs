//! pm_net: the simulated rig of a scenario over UDP, for hardware-in-the-loop runs in another process
//! (docs/udp.md). [`wire`] is the datagram layout (little-endian, a magic, a version, a sequence number
//! and a CRC-32), written so that a lab's I/O computer, a microcontroller on Ethernet or a Simulink
//! Real-Time UDP block can speak it; [`RigServer`] serves a scenario's rig (truth plant, sensors, faults)
//! in real time on its own clock or in lockstep, one sample per command; [`UdpIo`] is the runner's driver
//! of such a server (`pm-axis run --io udp://H:P`, `pm_axis.UdpIO`, `pmx_io_udp`). Datagrams that fail
//! the checks, come from another peer or arrive out of order are counted and ignored. [`c_driver`] is
//! the driver interface of the C ABI (`pmx_io`) and the loader of a driver from a shared library
//! (`pm_axis.NativeIO`).

pub mod c_driver;
mod client;
mod server;
pub mod wire;

pub use client::{UdpCounts, UdpIo};
pub use server::{RigServer, ServerCounts};
