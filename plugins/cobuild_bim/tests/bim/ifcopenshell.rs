//! ifcopenshell
