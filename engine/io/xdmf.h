// XDMF 3 sidecar of a result file, so that ParaView (XDMF3 reader) or VisIt open it.
//
// Two temporal collections read the HDF5 datasets in place through hyperslabs:
//   - "carriers": per snapshot a Polyvertex grid of the carrier centres (particles/carriers/
//     position/value[k]) with every stored per-carrier array as an attribute (vectors for
//     velocity, angular_velocity, magnetic_moment, force; scalars for radius and id);
//   - "potential" (when fields/potential exists): per snapshot a 2D CoRectMesh of the potential.
// Datasets are referenced as "<h5_name>:/path", so the sidecar must sit next to the .h5 file.
#pragma once

#include <string>

#include "io/hdf5_file.h"

namespace magbrush {

// The XDMF text describing the result `file`, referring to it as `h5_name`.
std::string result_xdmf(const H5File& file, const std::string& h5_name);

}  // namespace magbrush
