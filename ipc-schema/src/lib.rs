//! Every message that crosses a hilrig process boundary, the service names of a rig, and the one function per service that opens it.
