//! A model's identity: the FMI 2.0 GUID and the FMI 3.0 instantiation
//! token — name-based UUIDs of the description each belongs to, so that
//! any change of a variable gives a new one — and the tag derived from the
//! GUID that marks the model's instances. Each is made on first use and
//! kept in the table. This sits above the table and both description
//! writers, so that the table does not know how descriptions are written.

use crate::table::ModelTable;

impl<M> ModelTable<M> {
    /// The GUID derived from the FMI 2.0 description's content.
    pub fn guid(&self) -> &str {
        self.guid.get_or_init(|| crate::fmi2::xml::guid_of(self))
    }

    /// The FMI 3.0 instantiation token (it hashes the whole FMI 3.0
    /// description; every fmi3Instantiate* compares with it).
    pub fn instantiation_token(&self) -> &str {
        self.token3
            .get_or_init(|| crate::fmi3::xml::instantiation_token(self))
    }

    /// The tag of this model's instances (from the GUID: another build of
    /// another table gets another tag).
    pub(crate) fn tag(&self) -> u64 {
        *self
            .tag
            .get_or_init(|| crate::snapshot::fnv1a(self.guid().as_bytes()))
    }
}
