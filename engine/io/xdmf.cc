#include "io/xdmf.h"

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <vector>

namespace magbrush {
namespace {

// Shortest of %.15g..%.17g that reads back to the same double.
std::string num(double v) {
  char buf[32];
  for (int precision = 15; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

// <DataItem> selecting row k of the dataset `path` of shape dims (first dimension = time).
std::string row_item(const std::string& h5, const std::string& path,
                     const std::vector<hsize_t>& dims, hsize_t k, const char* number_type) {
  std::ostringstream start, stride, count, all, row;
  for (std::size_t d = 0; d < dims.size(); ++d) {
    start << (d ? " " : "") << (d == 0 ? k : 0);
    stride << (d ? " " : "") << 1;
    count << (d ? " " : "") << (d == 0 ? 1 : dims[d]);
    all << (d ? " " : "") << dims[d];
    if (d > 0) row << (d > 1 ? " " : "") << dims[d];
  }
  std::ostringstream s;
  s << "<DataItem ItemType=\"HyperSlab\" Dimensions=\"" << row.str() << "\">\n"
    << "  <DataItem Dimensions=\"3 " << dims.size() << "\" Format=\"XML\">" << start.str() << " "
    << stride.str() << " " << count.str() << "</DataItem>\n"
    << "  <DataItem Dimensions=\"" << all.str() << "\" NumberType=\"" << number_type
    << "\" Precision=\"8\" Format=\"HDF\">" << h5 << ":" << path << "</DataItem>\n"
    << "</DataItem>\n";
  return s.str();
}

void carriers(const H5File& f, const std::string& h5, std::ostringstream& out) {
  if (!f.contains("particles/carriers/position/value")) return;
  const H5Group c = f.open_group("particles/carriers");
  const std::vector<double> times = c.read_doubles("position/time");
  const std::vector<hsize_t> pos_dims = c.open_dataset("position/value").shape();
  const hsize_t n = pos_dims.size() > 1 ? pos_dims[1] : 0;
  out << "  <Grid Name=\"carriers\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (hsize_t k = 0; k < times.size(); ++k) {
    out << "   <Grid Name=\"carriers_" << k << "\" GridType=\"Uniform\">\n"
        << "    <Time Value=\"" << num(times[k]) << "\"/>\n"
        << "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\"/>\n"
        << "    <Geometry GeometryType=\"XYZ\">\n"
        << row_item(h5, "/particles/carriers/position/value", pos_dims, k, "Float")
        << "    </Geometry>\n";
    for (const std::string& name : c.members()) {
      if (name == "position" || name == "box" || !c.contains(name + "/value")) continue;
      const H5Dataset d = c.open_dataset(name + "/value");
      const std::vector<hsize_t> dims = d.shape();
      if (dims.empty() || dims[0] <= k) continue;
      const bool vector = dims.size() == 3 && dims[2] == 3;
      out << "    <Attribute Name=\"" << name << "\" AttributeType=\""
          << (vector ? "Vector" : "Scalar") << "\" Center=\"Node\">\n"
          << row_item(h5, "/particles/carriers/" + name + "/value", dims, k,
                      name == "id" ? "Int" : "Float")
          << "    </Attribute>\n";
    }
    out << "   </Grid>\n";
  }
  out << "  </Grid>\n";
}

void potential(const H5File& f, const std::string& h5, std::ostringstream& out) {
  if (!f.contains("fields/potential/value")) return;
  const H5Group g = f.open_group("fields/potential");
  const std::vector<double> times = g.read_doubles("time");
  const std::vector<hsize_t> dims = g.open_dataset("value").shape();  // [T, ny, nx]
  if (dims.size() != 3) return;
  out << "  <Grid Name=\"potential\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (hsize_t k = 0; k < times.size(); ++k) {
    // XDMF orders 2D CoRectMesh dimensions and origins slowest first: (y, x).
    out << "   <Grid Name=\"potential_" << k << "\" GridType=\"Uniform\">\n"
        << "    <Time Value=\"" << num(times[k]) << "\"/>\n"
        << "    <Topology TopologyType=\"2DCoRectMesh\" Dimensions=\"" << dims[1] << " " << dims[2]
        << "\"/>\n"
        << "    <Geometry GeometryType=\"ORIGIN_DXDY\">\n"
        << "     <DataItem Dimensions=\"2\" Format=\"XML\">" << num(g.attribute_double("y_min_m"))
        << " " << num(g.attribute_double("x_min_m")) << "</DataItem>\n"
        << "     <DataItem Dimensions=\"2\" Format=\"XML\">" << num(g.attribute_double("dy_m"))
        << " " << num(g.attribute_double("dx_m")) << "</DataItem>\n"
        << "    </Geometry>\n"
        << "    <Attribute Name=\"potential_V\" AttributeType=\"Scalar\" Center=\"Node\">\n"
        << row_item(h5, "/fields/potential/value", dims, k, "Float") << "    </Attribute>\n"
        << "   </Grid>\n";
  }
  out << "  </Grid>\n";
}

}  // namespace

std::string result_xdmf(const H5File& file, const std::string& h5_name) {
  std::ostringstream out;
  out << "<?xml version=\"1.0\" ?>\n"
      << "<Xdmf Version=\"3.0\">\n"
      << " <Domain>\n";
  carriers(file, h5_name, out);
  potential(file, h5_name, out);
  out << " </Domain>\n"
      << "</Xdmf>\n";
  return out.str();
}

}  // namespace magbrush
