//! XML documents from serde structs through quick-xml: the model descriptions of both FMI
//! versions and the SSP system description are written the same way.

use serde::Serialize;

/// `document` as an indented XML file (declaration first, newline last) with root `root`.
pub fn render<T: Serialize>(root: &str, document: &T) -> Result<String, String> {
    let mut xml = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let mut serializer = quick_xml::se::Serializer::with_root(&mut xml, Some(root))
        .map_err(|e| format!("root element {root}: {e}"))?;
    serializer.indent(' ', 2);
    document.serialize(serializer).map_err(|e| e.to_string())?;
    xml.push('\n');
    Ok(xml)
}
