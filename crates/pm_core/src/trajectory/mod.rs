//! Every reference the cascade tracks: the trajectory's rest-to-rest moves ([`Moves`], the polynomial
//! `35 s^4 - 84 s^5 + 70 s^6 - 20 s^7`), the [`Reference`] on the inner grid built from them or from
//! sampled arrays, and the braking profile ([`Brake`]) that replaces it in the supervisor's safe state.
//! The cascade follows whatever reference it is given; it does not know who gave it.

mod brake;
mod moves;
mod reference;

pub use brake::{Brake, BRAKE_DECELERATION, MIN_BRAKE_TIME, STOP_CLEARANCE};
pub use moves::{rest_to_rest, Channel, Move, Moves};
pub use reference::{RefSample, Reference};
